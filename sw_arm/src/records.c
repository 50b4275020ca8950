/* psdrx JSON-lines records (jansson parser, snprintf formatter). */
#include "psdrx/records.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const rec_names[] = {"ok", "bad_json", "missing_field", "bad_field",
                                        "non_finite"};

const char *psdrx_rec_status_name(psdrx_rec_status st)
{
    if ((unsigned)st >= sizeof rec_names / sizeof rec_names[0])
        return "unknown";
    return rec_names[st];
}

static psdrx_rec_status num_field(json_t *v, double *out)
{
    if (!json_is_number(v))
        return PSDRX_REC_BAD_FIELD;
    *out = json_number_value(v);
    return isfinite(*out) ? PSDRX_REC_OK : PSDRX_REC_NONFINITE;
}

psdrx_rec_status psdrx_record_parse(const char *line, size_t len, psdrx_record *rec, char *msg,
                                    size_t msglen)
{
    json_error_t je;
    memset(rec, 0, sizeof *rec);
    msg[0] = '\0';
    json_t *root = json_loadb(line, len, JSON_REJECT_DUPLICATES,
                              &je);
    if (!root) {
        /* jansson rejects 1e999 with "real number overflow": a non-finite value */
        if (strstr(je.text, "overflow")) {
            snprintf(msg, msglen, "number out of range (non-finite): %s", je.text);
            return PSDRX_REC_NONFINITE;
        }
        snprintf(msg, msglen, "invalid JSON at column %d: %s", je.column, je.text);
        return PSDRX_REC_BAD_JSON;
    }
    psdrx_rec_status st = PSDRX_REC_OK;
    if (!json_is_object(root)) {
        snprintf(msg, msglen, "line is not a JSON object");
        st = PSDRX_REC_BAD_JSON;
        goto out;
    }
    json_t *t = json_object_get(root, "t");
    json_t *ag = json_object_get(root, "agent");
    json_t *v = json_object_get(root, "v");
    if (t && json_is_number(t) && isfinite(json_number_value(t))) {
        rec->t = json_number_value(t);
        rec->has_t = 1;
    }
    if (ag && json_is_integer(ag)) {
        rec->agent = json_integer_value(ag);
        rec->has_agent = 1;
    }
    if (!t || !ag || !v) {
        snprintf(msg, msglen, "missing field \"%s\"", !t ? "t" : !ag ? "agent" : "v");
        st = PSDRX_REC_MISSING;
        goto out;
    }
    if ((st = num_field(t, &rec->t)) != PSDRX_REC_OK) {
        snprintf(msg, msglen, "field \"t\" must be a finite number");
        goto out;
    }
    if (!json_is_integer(ag)) {
        snprintf(msg, msglen, "field \"agent\" must be an integer");
        st = PSDRX_REC_BAD_FIELD;
        goto out;
    }
    if (!json_is_array(v) || json_array_size(v) != PSDRX_NCH) {
        snprintf(msg, msglen, "field \"v\" must be an array of 4 numbers [X1, X2, Y1, Y2]");
        st = PSDRX_REC_BAD_FIELD;
        goto out;
    }
    for (size_t i = 0; i < PSDRX_NCH; i++) {
        if ((st = num_field(json_array_get(v, i), &rec->v[i])) != PSDRX_REC_OK) {
            snprintf(msg, msglen, "field \"v\"[%zu] must be a finite number", i);
            goto out;
        }
    }
out:
    json_decref(root);
    return st;
}

size_t psdrx_format_result(char *buf, size_t buflen, const psdrx_record *rec,
                           const char *status, const psdrx_position *pos)
{
    return psdrx_format_result_ex(buf, buflen, rec, status, pos, 0);
}

size_t psdrx_format_result_ex(char *buf, size_t buflen, const psdrx_record *rec,
                              const char *status, const psdrx_position *pos, int with_meas)
{
    int n = 0;
    char tbuf[32], abuf[32];
    if (rec && rec->has_t)
        snprintf(tbuf, sizeof tbuf, "%.17g", rec->t);
    else
        strcpy(tbuf, "null");
    if (rec && rec->has_agent)
        snprintf(abuf, sizeof abuf, "%lld", rec->agent);
    else
        strcpy(abuf, "null");
    if (strcmp(status, "ok") == 0 && pos && with_meas) {
        n = snprintf(buf, buflen,
                     "{\"t\": %s, \"agent\": %s, \"x\": %.17g, \"y\": %.17g, \"z\": %.17g, "
                     "\"theta_x\": %.17g, \"theta_y\": %.17g, \"impact\": [%.17g, %.17g], "
                     "\"meas\": [%.17g, %.17g], \"status\": \"ok\"}\n",
                     tbuf, abuf, pos->x, pos->y, pos->z, pos->theta_x, pos->theta_y,
                     pos->impact_x, pos->impact_y, pos->meas_x, pos->meas_y);
    } else if (strcmp(status, "ok") == 0 && pos) {
        n = snprintf(buf, buflen,
                     "{\"t\": %s, \"agent\": %s, \"x\": %.17g, \"y\": %.17g, \"z\": %.17g, "
                     "\"theta_x\": %.17g, \"theta_y\": %.17g, \"impact\": [%.17g, %.17g], "
                     "\"status\": \"ok\"}\n",
                     tbuf, abuf, pos->x, pos->y, pos->z, pos->theta_x, pos->theta_y,
                     pos->impact_x, pos->impact_y);
    } else {
        n = snprintf(buf, buflen, "{\"t\": %s, \"agent\": %s, \"status\": \"%s\"}\n", tbuf,
                     abuf, status);
    }
    if (n < 0 || (size_t)n >= buflen)
        return 0;
    return (size_t)n;
}

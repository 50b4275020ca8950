/*
 * psdrx JSON-lines records: parse one input line {"t": s, "agent": id, "v": [X1,X2,Y1,Y2]}
 * (yyjson, strict RFC 8259, duplicate keys rejected) and format one output line into the
 * caller's buffer (numbers by yyjson's shortest round-trip writer; no allocation).
 * Both are reentrant (no global state).
 */
#ifndef PSDRX_RECORDS_H
#define PSDRX_RECORDS_H

#include <stddef.h>

#include "psdrx/core.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    PSDRX_REC_OK = 0,
    PSDRX_REC_BAD_JSON,               /* "bad_json": not a JSON object */
    PSDRX_REC_MISSING,                /* "missing_field": t, agent or v absent */
    PSDRX_REC_BAD_FIELD,              /* "bad_field": wrong type or v not 4 numbers */
    PSDRX_REC_NONFINITE,              /* "non_finite": a number overflows double */
} psdrx_rec_status;

const char *psdrx_rec_status_name(psdrx_rec_status st);

typedef struct {
    double t;                         /* [s] */
    long long agent;
    double v[PSDRX_NCH];
    int has_t, has_agent;             /* for error lines: which fields could be read */
} psdrx_record;

/* Parse one line (len bytes, need not be NUL-terminated). msg gets a human-readable reason.
 * Lines up to ~2 KiB are parsed from an on-stack pool, longer ones with malloc. */
psdrx_rec_status psdrx_record_parse(const char *line, size_t len, psdrx_record *rec, char *msg,
                                    size_t msglen);

/* Format an output line (with '\n'); pos is used only when status is "ok".
 * Returns the number of bytes written (excluding the NUL), or 0 if buf is too small
 * (>= 512 bytes always suffices). Numbers: the shortest text that reads back to the same
 * double (integral values as "2500.0"); `agent` as an integer; t/agent null when absent. */
size_t psdrx_format_result(char *buf, size_t buflen, const psdrx_record *rec,
                           const char *status, const psdrx_position *pos);
/* Same, with "meas": [x, y] (measured impact point of eq 1-2, before undistortion) added to
 * "ok" lines when with_meas != 0. */
size_t psdrx_format_result_ex(char *buf, size_t buflen, const psdrx_record *rec,
                              const char *status, const psdrx_position *pos, int with_meas);

#ifdef __cplusplus
}
#endif
#endif

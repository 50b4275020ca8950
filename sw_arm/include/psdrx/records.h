/*
 * psdrx JSON-lines records: parse one input line
 *   {"t": s, "agent": id, "v": [X1, X2, Y1, Y2]}
 * plus the keys `psdrx run --raw` adds ("seq", "set", "wall", "status"), strict RFC 8259 with
 * duplicate keys rejected, and format one output line (JSON or CSV) into the caller's buffer.
 * Numbers are written as the shortest text that reads back to the same double (numconv.h).
 * The reader matches the fixed layout psdrx run writes literal by literal, has a single-pass
 * path for any other line of this schema and falls back to the yyjson
 * reader (json.h) for everything else, so all three give the same record and status for
 * every line. Reentrant (no global state), no allocation for lines up to ~2 KiB.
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
    PSDRX_REC_BAD_JSON,               /* "bad_json": not a JSON object (or longer than allowed) */
    PSDRX_REC_MISSING,                /* "missing_field": t, agent or v absent */
    PSDRX_REC_BAD_FIELD,              /* "bad_field": wrong type, v not 4 numbers, status not
                                         one of psdrx run's, seq/set not a count */
    PSDRX_REC_NONFINITE,              /* "non_finite": a number overflows double */
} psdrx_rec_status;

const char *psdrx_rec_status_name(psdrx_rec_status st);

typedef struct {
    double t;                         /* [s] */
    long long agent;
    double v[PSDRX_NCH];
    int has_t, has_agent, has_v;      /* for error lines: which fields could be read */
    int no_agent;                     /* the line concerns no agent (pl_restart): no "agent" */
    /* psdrx run's fields, carried through solve */
    unsigned long long seq, set;      /* line number per receiver, result set number */
    double wall;                      /* CLOCK_REALTIME of the set [s since the epoch] */
    int has_seq, has_set, has_wall;
    const char *status;               /* the line's "status" (a constant name), NULL if absent */
    double dt;                        /* "dt" of a Gold line: its chip weights' centroid minus
                                         the period's centre [s] (psdrx/motion.h) */
    int has_dt;
} psdrx_record;

#define PSDRX_REC_MAX_DT 1.0          /* |"dt"| limit [s] (half the longest Gold period: 20 ms) */

/* A "status" value a line may carry: ok, adc_saturated (solve and keep the status), and the
 * statuses passed through without solving: no_signal, not_detected, pl_restart and the
 * solver's statuses (psdrx_status_name). NULL if name (n bytes) is none of them. */
const char *psdrx_rec_upstream_status(const char *name, size_t n);
/* 1 if a line with this upstream status is solved (NULL, "ok", "adc_saturated") */
int psdrx_rec_solves(const char *status);

/* Parse one line (len bytes, need not be NUL-terminated). msg gets a human-readable reason.
 * "v" is required unless the status is passed through; "agent" unless it is pl_restart. */
psdrx_rec_status psdrx_record_parse(const char *line, size_t len, psdrx_record *rec, char *msg,
                                    size_t msglen);

/* The same through the yyjson reader alone: the reference the single-pass reader is checked
 * against (tests, fuzzer). */
psdrx_rec_status psdrx_record_parse_full(const char *line, size_t len, psdrx_record *rec,
                                         char *msg, size_t msglen);
/* 1 if two parsed records hold the same fields (doubles bit for bit) */
int psdrx_record_equal(const psdrx_record *a, const psdrx_record *b);

/* Room that always suffices for one formatted line (JSON or CSV, with its NUL) */
#define PSDRX_REC_LINE_MAX 640

/* Format an output line (with '\n' and a NUL): {"seq", "set", "t", "wall", "agent", ...,
 * "status"} with seq/set/wall only when the record has them, "agent" null when unreadable and
 * absent for no_agent; the position (x, y, z, theta_x, theta_y, impact) when pos != NULL and
 * the status is "ok" or "adc_saturated". Returns the number of bytes written (excluding the
 * NUL), or 0 if buf is too small (PSDRX_REC_LINE_MAX always suffices) or the status name
 * needs escaping. Numbers: shortest round trip (integral values as "2500.0"); t null when
 * absent. */
size_t psdrx_format_result(char *buf, size_t buflen, const psdrx_record *rec,
                           const char *status, const psdrx_position *pos);
/* Same, with "meas": [x, y] (measured impact point of eq 1-2, before undistortion) added to
 * lines with a position when with_meas != 0. */
size_t psdrx_format_result_ex(char *buf, size_t buflen, const psdrx_record *rec,
                              const char *status, const psdrx_position *pos, int with_meas);
/* psdrx run --raw: {"seq", "set", "t", "wall", "agent", "v": [X1, X2, Y1, Y2]} (v when v !=
 * NULL) with "status" unless it is "ok". */
size_t psdrx_format_raw(char *buf, size_t buflen, const psdrx_record *rec, const char *status,
                        const double *v);

/* CSV (RFC 4180, no quoting needed: numbers and status names only): the header line, then
 * one line per record with empty fields for what the line does not have. raw: the columns of
 * psdrx_format_raw (v_x1 .. v_y2) instead of the position. */
size_t psdrx_format_csv_header(char *buf, size_t buflen, int raw);
size_t psdrx_format_csv(char *buf, size_t buflen, const psdrx_record *rec, const char *status,
                        const psdrx_position *pos, const double *v, int raw);

#ifdef __cplusplus
}
#endif
#endif

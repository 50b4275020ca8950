/* Unit tests of the JSON-lines record parser and formatter (every input status). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <stdio.h>
#include <yyjson.h>

#include "psdrx/lines.h"
#include "psdrx/records.h"

static psdrx_rec_status parse(const char *s, psdrx_record *r)
{
    char msg[256];
    psdrx_rec_status st = psdrx_record_parse(s, strlen(s), r, msg, sizeof msg);
    if (st != PSDRX_REC_OK)
        assert_true(strlen(msg) > 5);
    return st;
}

static void test_parse(void **state)
{
    (void)state;
    psdrx_record r;
    assert_int_equal(parse("{\"t\": 0.01, \"agent\": 3, \"v\": [1, 2.5, 3e2, -4]}", &r),
                     PSDRX_REC_OK);
    assert_true(r.t == 0.01 && r.agent == 3 && r.v[1] == 2.5 && r.v[2] == 300 && r.v[3] == -4);
    assert_int_equal(parse("{\"v\": [1, 2, 3, 4], \"agent\": 1, \"t\": 5, \"x\": {}}", &r),
                     PSDRX_REC_OK);
    /* not NUL-terminated: only len bytes are read */
    const char *s = "{\"t\": 1, \"agent\": 1, \"v\": [1, 1, 1, 1]}garbage";
    char msg[64];
    assert_int_equal(psdrx_record_parse(s, strlen(s) - 7, &r, msg, sizeof msg), PSDRX_REC_OK);
}

static void test_statuses(void **state)
{
    (void)state;
    psdrx_record r;
    assert_int_equal(parse("", &r), PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1,", &r), PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("[1, 2]", &r), PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": NaN, \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1, \"t\": 2, \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"agent\": 1, \"v\": [1,1,1,1]}", &r), PSDRX_REC_MISSING);
    assert_int_equal(parse("{\"t\": 1, \"v\": [1,1,1,1]}", &r), PSDRX_REC_MISSING);
    assert_true(r.has_t && !r.has_agent);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1}", &r), PSDRX_REC_MISSING);
    assert_int_equal(parse("{\"t\": \"1\", \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1.5, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1]}", &r), PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,null]}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": {\"a\": 1}}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1e400,1,1]}", &r),
                     PSDRX_REC_NONFINITE);
    assert_string_equal(psdrx_rec_status_name(PSDRX_REC_NONFINITE), "non_finite");
    assert_string_equal(psdrx_rec_status_name((psdrx_rec_status)42), "unknown");
}

static void test_yyjson_edges(void **state)
{
    (void)state;
    psdrx_record r;
    /* duplicates anywhere, also after unescaping, and in objects large enough to be sorted */
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1], \"x\": {\"a\": 1, \"a\": 2}}",
                           &r), PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1, \"\\u0074\": 2, \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1], \"y\": [[{\"b\": 1, \"b\": 1}]]}",
                           &r), PSDRX_REC_BAD_JSON);
    char big[4096];
    for (int dup = 0; dup < 2; dup++) {
        int n = snprintf(big, sizeof big, "{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1]");
        for (int k = 0; k < 40; k++)
            n += snprintf(big + n, sizeof big - (size_t)n, ", \"k%d\": %d", k, k);
        n += snprintf(big + n, sizeof big - (size_t)n, dup ? ", \"k7\": 0}" : ", \"k40\": 0}");
        assert_int_equal(parse(big, &r), dup ? PSDRX_REC_BAD_JSON : PSDRX_REC_OK);
    }
    /* a line longer than the reader's stack pool: heap fallback, same result */
    size_t len = 100000;
    char *lng = malloc(len + 64);
    assert_non_null(lng);
    int n = snprintf(lng, 64, "{\"t\": 2, \"agent\": 4, \"v\": [1,2,3,4], \"pad\": \"");
    memset(lng + n, 'a', len);
    strcpy(lng + n + len, "\"}");
    assert_int_equal(parse(lng, &r), PSDRX_REC_OK);
    assert_true(r.t == 2 && r.agent == 4 && r.v[3] == 4);
    free(lng);
    /* agent: any JSON integer in the signed 64-bit range */
    assert_int_equal(parse("{\"t\": 1, \"agent\": 9223372036854775807, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_OK);
    assert_true(r.agent == INT64_MAX);
    assert_int_equal(parse("{\"t\": 1, \"agent\": -9223372036854775808, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_OK);
    assert_true(r.agent == INT64_MIN);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 9223372036854775808, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_true(r.has_t && !r.has_agent);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1e2, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_FIELD);
    /* strict JSON: trailing garbage, comments, trailing commas, Infinity, bad UTF-8 */
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1]} x", &r), PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1]}  \t", &r), PSDRX_REC_OK);
    assert_int_equal(parse("{\"t\": 1, /* c */ \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1],}", &r), PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": Infinity, \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1], \"s\": \"\xff\"}", &r),
                     PSDRX_REC_BAD_JSON);
    assert_int_equal(parse("{\"t\": -1e999, \"agent\": 1, \"v\": [1,1,1,1]}", &r),
                     PSDRX_REC_NONFINITE);
    assert_int_equal(parse("{\"t\": 1, \"agent\": 1, \"v\": [1,1,1,1e-999]}", &r), PSDRX_REC_OK);
    assert_true(r.v[3] == 0.0);
}

static double num_at(yyjson_val *o, const char *key, int idx)
{
    yyjson_val *v = yyjson_obj_get(o, key);
    if (idx >= 0)
        v = yyjson_arr_get(v, (size_t)idx);
    assert_true(yyjson_is_num(v));
    return yyjson_get_num(v);
}

static void test_format_roundtrip(void **state)
{
    (void)state;
    psdrx_record r = {.t = 0.1 + 0.2, .agent = -5, .has_t = 1, .has_agent = 1};
    psdrx_position p = {1.0 / 3, -2e-17, 2500.123456789012, 0.1, -0.2, 4.4999999, -1e-300};
    p.meas_x = 5e-324;
    p.meas_y = -1.7976931348623157e308;
    char buf[512];
    for (int meas = 0; meas < 2; meas++) {
        size_t n = psdrx_format_result_ex(buf, sizeof buf, &r, "ok", &p, meas);
        assert_true(n > 0 && buf[n - 1] == '\n' && strlen(buf) == n);
        yyjson_doc *d = yyjson_read(buf, n, 0);
        assert_non_null(d);
        yyjson_val *o = yyjson_doc_get_root(d);
        assert_true(num_at(o, "t", -1) == 0.1 + 0.2);
        assert_true(yyjson_is_int(yyjson_obj_get(o, "agent")) &&
                    yyjson_get_sint(yyjson_obj_get(o, "agent")) == -5);
        assert_true(num_at(o, "x", -1) == 1.0 / 3 && num_at(o, "y", -1) == -2e-17);
        assert_true(num_at(o, "z", -1) == p.z && num_at(o, "theta_x", -1) == 0.1);
        assert_true(num_at(o, "theta_y", -1) == -0.2);
        assert_true(num_at(o, "impact", 0) == 4.4999999 && num_at(o, "impact", 1) == -1e-300);
        assert_int_equal(yyjson_obj_get(o, "meas") != NULL, meas);
        if (meas)
            assert_true(num_at(o, "meas", 0) == 5e-324 &&
                        num_at(o, "meas", 1) == -1.7976931348623157e308);
        assert_string_equal(yyjson_get_str(yyjson_obj_get(o, "status")), "ok");
        yyjson_doc_free(d);
        /* a buffer of exactly n + 1 bytes suffices, n bytes do not */
        char exact[512];
        assert_int_equal(psdrx_format_result_ex(exact, n + 1, &r, "ok", &p, meas), n);
        assert_int_equal(psdrx_format_result_ex(exact, n, &r, "ok", &p, meas), 0);
    }
    /* shortest round trip: 0.1 is "0.1", not 0.10000000000000001 */
    psdrx_record r1 = {.t = 0.1, .agent = 7, .has_t = 1, .has_agent = 1};
    psdrx_format_result(buf, sizeof buf, &r1, "off_sensor", NULL);
    assert_string_equal(buf, "{\"t\": 0.1, \"agent\": 7, \"status\": \"off_sensor\"}\n");
    psdrx_record bad = {0};
    size_t n = psdrx_format_result(buf, sizeof buf, &bad, "bad_json", NULL);
    assert_string_equal(buf, "{\"t\": null, \"agent\": null, \"status\": \"bad_json\"}\n");
    assert_int_equal(n, strlen(buf));
    assert_int_equal(psdrx_format_result(buf, 10, &r, "ok", &p), 0);
    assert_int_equal(psdrx_format_result(buf, sizeof buf, &r, "bad\"name", NULL), 0);
    /* a non-finite number (never on an ok line from psdrx_solve) is written as null */
    psdrx_position q = p;
    q.x = NAN;
    n = psdrx_format_result(buf, sizeof buf, &r, "ok", &q);
    assert_non_null(strstr(buf, "\"x\": null,"));
}

/* statuses of run through the reader: kept, v not needed when passed through, no agent on
 * pl_restart, seq / set / wall read and checked */
static void test_upstream(void **state)
{
    (void)state;
    psdrx_record r;
    assert_int_equal(parse("{\"seq\": 7, \"set\": 3, \"t\": 0.5, \"wall\": 1797350000.25, "
                           "\"agent\": 2, \"v\": [1, 2, 3, 4], \"status\": \"adc_saturated\"}",
                           &r), PSDRX_REC_OK);
    assert_true(r.has_seq && r.seq == 7 && r.has_set && r.set == 3 && r.has_wall &&
                r.wall == 1797350000.25 && r.has_v);
    assert_string_equal(r.status, "adc_saturated");
    assert_true(psdrx_rec_solves(r.status));
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": \"no_signal\"}", &r),
                     PSDRX_REC_OK);
    assert_false(psdrx_rec_solves(r.status) || r.has_v);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": \"not_detected\"}", &r),
                     PSDRX_REC_OK);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": \"off_sensor\"}", &r),
                     PSDRX_REC_OK);
    assert_int_equal(parse("{\"set\": 4, \"t\": 0.5, \"status\": \"pl_restart\"}", &r),
                     PSDRX_REC_OK);
    assert_true(r.no_agent && !r.has_agent);
    char buf[PSDRX_REC_LINE_MAX];
    psdrx_format_result(buf, sizeof buf, &r, r.status, NULL);
    assert_string_equal(buf, "{\"set\": 4, \"t\": 0.5, \"status\": \"pl_restart\"}\n");
    /* v is still required when the line is solved; agent on all but pl_restart */
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": \"ok\"}", &r),
                     PSDRX_REC_MISSING);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": \"adc_saturated\"}", &r),
                     PSDRX_REC_MISSING);
    assert_int_equal(parse("{\"t\": 0.5, \"status\": \"no_signal\"}", &r), PSDRX_REC_MISSING);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": \"bogus\"}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_true(r.has_agent && r.agent == 2);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"status\": 3}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"v\": [1,1,1,1], \"seq\": -1}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"v\": [1,1,1,1], \"set\": 1.5}", &r),
                     PSDRX_REC_BAD_FIELD);
    assert_int_equal(parse("{\"t\": 0.5, \"agent\": 2, \"v\": [1,1,1,1], \"wall\": \"x\"}",
                           &r), PSDRX_REC_BAD_FIELD);
    /* run's raw and position lines in CSV: a header and the same numbers as the JSON */
    psdrx_record w = {.t = 0.0097689, .agent = 3, .has_t = 1, .has_agent = 1, .seq = 5,
                      .set = 2, .wall = 1797350000.5, .has_seq = 1, .has_set = 1,
                      .has_wall = 1};
    double v[4] = {0.25, 1.5, 2e-7, 300.0};
    assert_int_equal(psdrx_format_csv_header(buf, sizeof buf, 1),
                     strlen("seq,set,t,wall,agent,status,v_x1,v_x2,v_y1,v_y2\n"));
    psdrx_format_csv(buf, sizeof buf, &w, "ok", NULL, v, 1);
    assert_string_equal(buf, "5,2,0.0097689,1797350000.5,3,ok,0.25,1.5,2e-7,300.0\n");
    psdrx_format_csv(buf, sizeof buf, &w, "no_signal", NULL, NULL, 0);
    assert_string_equal(buf, "5,2,0.0097689,1797350000.5,3,no_signal,,,,,,,\n");
    psdrx_format_raw(buf, sizeof buf, &w, "adc_saturated", v);
    assert_string_equal(buf, "{\"seq\": 5, \"set\": 2, \"t\": 0.0097689, \"wall\": "
                             "1797350000.5, \"agent\": 3, \"v\": [0.25, 1.5, 2e-7, 300.0], "
                             "\"status\": \"adc_saturated\"}\n");
}

/* the single-pass readers (run's fixed layout, then any key order) against the yyjson reader
 * on run's lines and many mutations of them (bytes replaced, inserted, deleted; 100,000
 * lines): the same status and record every time */
static void test_fast_equals_full(void **state)
{
    (void)state;
    static const char *const seeds[] = {
        "{\"t\": 0.0097689, \"agent\": 1, \"v\": [14.659694336779328, 192.26186638271227, "
        "24.154969624336825, 116.68407113000677]}",
        "{\"seq\": 12, \"set\": 3, \"t\": 1e-3, \"wall\": 1797350000.125, \"agent\": -7, "
        "\"v\": [0, -0.0, 1E5, 2.5e-300], \"status\": \"adc_saturated\"}",
        " { \"v\" : [ 1 , 2 , 3 , 4 ] , \"agent\" : 0 , \"t\" : -0.5 } \t",
        "{\"set\": 9, \"t\": 2, \"status\": \"pl_restart\"}",
        "{\"seq\": 4, \"set\": 1, \"t\": 0.5, \"wall\": 1797350000.125, \"agent\": 2, "
        "\"v\": [0, 1.5e3, 2E-310, 9007199254740993]}",
        "{\"t\": 0.001, \"agent\": 0, \"v\": [1, -0, 3e0, 4]}",
        "{\"t\": 5, \"agent\": 123456789012345678, \"status\": \"no_signal\"}",
    };
    static const char alphabet[] = "{}[]\",:.-+eE0123456789 \t\\tav_xs\x01\xc3";
    uint64_t rs = 12345;
    char line[512], msg[256];
    unsigned n_ok = 0;
    for (unsigned i = 0; i < 100000; i++) {
        const char *sd = seeds[i % (sizeof seeds / sizeof seeds[0])];
        size_t n = strlen(sd);
        memcpy(line, sd, n);
        unsigned edits = i % 4;
        for (unsigned e = 0; e < edits; e++) {
            rs = rs * 6364136223846793005u + 1442695040888963407u;
            size_t at = (size_t)(rs >> 33) % (n + 1);
            char ch = alphabet[(rs >> 20) % (sizeof alphabet - 1)];
            switch ((rs >> 8) % 3) {
            case 0: if (at < n) line[at] = ch; break;
            case 1: if (n < sizeof line - 1) { memmove(line + at + 1, line + at, n - at); line[at] = ch; n++; } break;
            default: if (at < n) { memmove(line + at, line + at + 1, n - at - 1); n--; } break;
            }
        }
        psdrx_record a, b;
        psdrx_rec_status sa = psdrx_record_parse(line, n, &a, msg, sizeof msg);
        psdrx_rec_status sb = psdrx_record_parse_full(line, n, &b, msg, sizeof msg);
        if (sa != sb || !psdrx_record_equal(&a, &b))
            fail_msg("readers differ (%d vs %d) on \"%.*s\"", sa, sb, (int)n, line);
        n_ok += sa == PSDRX_REC_OK;
    }
    assert_true(n_ok > 25000);
}

typedef struct {
    size_t lens[16];
    int too_long[16];
    char first[16];
    unsigned n;
} lines_seen;

static int on_line(void *ctx, const char *line, size_t len, int too_long)
{
    lines_seen *s = ctx;
    if (s->n < 16) {
        s->lens[s->n] = len;
        s->too_long[s->n] = too_long;
        s->first[s->n] = line && len ? line[0] : 0;
    }
    s->n++;
    return 0;
}

/* feed text in chunks of k bytes, then the end */
static void feed_all(psdrx_lines *lr, const char *text, size_t n, size_t k, lines_seen *s)
{
    size_t fed = 0;
    while (fed < n) {
        size_t room;
        char *at = psdrx_lines_space(lr, &room);
        size_t c = k < room ? k : room;
        if (c > n - fed)
            c = n - fed;
        memcpy(at, text + fed, c);
        fed += c;
        assert_int_equal(psdrx_lines_feed(lr, c, 0, on_line, s), 0);
    }
    size_t room;
    (void)psdrx_lines_space(lr, &room);
    assert_int_equal(psdrx_lines_feed(lr, 0, 1, on_line, s), 0);
}

static void test_lines(void **state)
{
    (void)state;
    psdrx_lines lr;
    char msg[160];
    assert_int_not_equal(psdrx_lines_init(&lr, 10, 1024, msg, sizeof msg), 0);
    assert_non_null(strstr(msg, "out of range"));
    /* an over-long line is reported once, the stream goes on; CR kept, last line unterminated */
    static char text[4096];
    size_t n = (size_t)snprintf(text, sizeof text, "short\r\n");
    memset(text + n, 'x', 1000);
    n += 1000;
    n += (size_t)snprintf(text + n, sizeof text - n, "\n\nnext");
    for (size_t k = 1; k <= 300; k += 37) {
        lines_seen s = {0};
        assert_int_equal(psdrx_lines_init(&lr, 100, 16, msg, sizeof msg), 0);
        feed_all(&lr, text, n, k, &s);
        assert_int_equal(s.n, 4);
        assert_true(s.lens[0] == 6 && s.first[0] == 's' && !s.too_long[0]);
        assert_true(s.too_long[1] && s.lens[1] == 0);
        assert_true(s.lens[2] == 0 && !s.too_long[2]);
        assert_true(s.lens[3] == 4 && s.first[3] == 'n');
        assert_true(lr.examined <= n);
        psdrx_lines_free(&lr);
    }
    /* linear time: a 16 MiB line in 64 KiB reads (as from a pipe) is scanned once, not once
       per read; a line that never ends gives one report and keeps the buffer's size */
    size_t big = 16u << 20;
    char *b = malloc(big + 1);
    assert_non_null(b);
    memset(b, 'y', big);
    b[big] = '\n';
    lines_seen s = {0};
    assert_int_equal(psdrx_lines_init(&lr, 32u << 20, 1u << 20, msg, sizeof msg), 0);
    feed_all(&lr, b, big + 1, 65536, &s);
    assert_true(s.n == 1 && s.lens[0] == big && !s.too_long[0]);
    assert_true(lr.examined == big + 1);
    psdrx_lines_free(&lr);
    memset(&s, 0, sizeof s);
    assert_int_equal(psdrx_lines_init(&lr, 65536, 1u << 20, msg, sizeof msg), 0);
    size_t cap = lr.cap;
    feed_all(&lr, b, big, 65536, &s); /* no newline at all */
    assert_true(s.n == 1 && s.too_long[0]);
    assert_true(lr.cap == cap && lr.examined == big);
    psdrx_lines_free(&lr);
    free(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_parse), cmocka_unit_test(test_statuses),
                                       cmocka_unit_test(test_yyjson_edges),
                                       cmocka_unit_test(test_format_roundtrip),
                                       cmocka_unit_test(test_upstream),
                                       cmocka_unit_test(test_fast_equals_full),
                                       cmocka_unit_test(test_lines)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}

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

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_parse), cmocka_unit_test(test_statuses),
                                       cmocka_unit_test(test_yyjson_edges),
                                       cmocka_unit_test(test_format_roundtrip)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* Unit tests of the JSON-lines record parser and formatter (every input status). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <jansson.h>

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

static void test_format_roundtrip(void **state)
{
    (void)state;
    psdrx_record r = {.t = 0.1 + 0.2, .agent = -5, .has_t = 1, .has_agent = 1};
    psdrx_position p = {1.0 / 3, -2e-17, 2500.123456789012, 0.1, -0.2, 4.4999999, -1e-300};
    char buf[512];
    size_t n = psdrx_format_result(buf, sizeof buf, &r, "ok", &p);
    assert_true(n > 0 && buf[n - 1] == '\n' && strlen(buf) == n);
    json_error_t je;
    json_t *o = json_loads(buf, 0, &je);
    assert_non_null(o);
    assert_true(json_number_value(json_object_get(o, "t")) == 0.1 + 0.2);
    assert_true(json_integer_value(json_object_get(o, "agent")) == -5);
    assert_true(json_number_value(json_object_get(o, "x")) == 1.0 / 3);
    assert_true(json_number_value(json_object_get(o, "z")) == p.z);
    assert_true(json_number_value(json_array_get(json_object_get(o, "impact"), 1)) == -1e-300);
    assert_string_equal(json_string_value(json_object_get(o, "status")), "ok");
    json_decref(o);
    psdrx_record bad = {0};
    n = psdrx_format_result(buf, sizeof buf, &bad, "bad_json", NULL);
    assert_string_equal(buf, "{\"t\": null, \"agent\": null, \"status\": \"bad_json\"}\n");
    assert_int_equal(psdrx_format_result(buf, 10, &r, "ok", &p), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_parse), cmocka_unit_test(test_statuses),
                                       cmocka_unit_test(test_format_roundtrip)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}

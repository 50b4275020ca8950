/* Unit tests of the configuration loader: the valid schema and a clear error for every
 * missing or malformed key. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "psdrx/config.h"

#define GOOD                                                                                  \
    "{\"psd\": {\"lx_mm\": 9.0, \"ly_mm\": 9.0}, \"lens\": {\"f_mm\": 16.0, \"cx_mm\": 0.1, " \
    "\"cy_mm\": -0.2, \"k1\": 0.01, \"k2\": 0.0}, \"plane\": [0, 0, -2, 5000], "               \
    "\"electrical\": {\"gain\": [1, 1.1, 0.9, 1], \"offset\": [0, 1, 2, 3]}}"

static void test_good(void **state)
{
    (void)state;
    psdrx_config c;
    char err[256];
    assert_int_equal(psdrx_config_parse(GOOD, "good", &c, err, sizeof err), 0);
    assert_true(c.model.lens.cx_mm == 0.1 && c.model.elec.gain[1] == 1.1);
    assert_true(c.model.plane.abcd[2] == 1.0 && c.model.plane.abcd[3] == -2500.0);
    assert_true(c.model.elec.noise_floor[0] == 0.0 && !c.run.present);
}

static void test_run_section(void **state)
{
    (void)state;
    const char *txt =
        "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, "
        "\"cy_mm\": 0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -1000], \"electrical\": "
        "{\"gain\": [1, 1, 1, 1], \"offset\": [0, 0, 0, 0], \"noise_floor\": [1, 2, 3, 4]}, "
        "\"run\": {\"window_ms\": 10, \"hop_ms\": 1, \"gold_n\": 10, \"agents\": "
        "[{\"id\": 1, \"band\": 2}, {\"id\": 7, \"gold_slot\": 1, \"gold_code\": 1024}],"
        " \"tone_coefs\": [[1, 2, -1], [3, 4, 4294967295]], \"noise_band\": false, "
        "\"noise_k\": [1.5, 0.5]}}";
    psdrx_config c;
    char err[256];
    assert_int_equal(psdrx_config_parse(txt, "run", &c, err, sizeof err), 0);
    assert_true(c.run.present && c.run.n_agents == 2 && c.run.gold_n == 10);
    assert_true(c.run.agent[0].kind == 0 && c.run.agent[0].band == 2);
    assert_true(c.run.agent[1].kind == 1 && c.run.agent[1].code == 1024 &&
                c.run.agent[1].slot == 1 && c.run.agent[1].id == 7);
    assert_true(c.model.elec.noise_floor[3] == 4.0 && c.run.hop_ms == 1.0);
    assert_true(c.run.n_coef_bands == 2 && c.run.n_coefs == 3 && c.run.coefs[0][2] == 0xffffffffu);
    assert_true(c.run.coefs[1][2] == 0xffffffffu && !c.run.noise_band);
    assert_true(c.run.noise_k[0] == 1.5 && c.run.noise_k[1] == 0.5 && c.run.noise_k[2] == 1.0);
    /* Gold defaults: the path's own thresholds and acquisition shift */
    assert_true(c.run.gold_thresh_peak2 == 0x20 && c.run.gold_thresh_mean == 0x100 &&
                c.run.gold_acq_shift == 8);
    {
        char t3[1200];
        const char *p = strstr(txt, "\"gold_n\": 10");
        assert_non_null(p);
        snprintf(t3, sizeof t3, "%.*s\"gold_acq_shift\": 11, %s", (int)(p - txt), txt, p);
        assert_int_equal(psdrx_config_parse(t3, "run", &c, err, sizeof err), 0);
        assert_true(c.run.gold_acq_shift == 11);
    }
    /* errors inside the run section */
    const char *bad[][2] = {
        {"\"gold_code\": 1024", "\"gold_code\": 1025"},
        {"\"window_ms\": 10", "\"window_ms\": 10.5"},
        {"{\"id\": 1, \"band\": 2}", "{\"id\": 1}"},
        {"{\"id\": 1, \"band\": 2}", "{\"id\": 1, \"band\": 2, \"tone_hz\": 4}"},
        {"[3, 4, 4294967295]", "[3, 4]"},
        {"\"noise_band\": false", "\"noise_band\": 0"},
        {"[1.5, 0.5]", "[1.5, -0.5]"},
        {"\"gold_n\": 10", "\"gold_n\": 10, \"gold_acq_shift\": 16"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char t2[1200];
        const char *p = strstr(txt, bad[i][0]);
        assert_non_null(p);
        snprintf(t2, sizeof t2, "%.*s%s%s", (int)(p - txt), txt, bad[i][1], p + strlen(bad[i][0]));
        if (psdrx_config_parse(t2, "run", &c, err, sizeof err) == 0)
            fail_msg("accepted bad run section %zu", i);
        assert_non_null(strstr(err, "run"));
    }
}

/* replace the first occurrence of `from` in GOOD by `to` and expect an error containing msg */
static void expect_error(const char *from, const char *to, const char *msg)
{
    char txt[1024], err[256];
    const char *p = strstr(GOOD, from);
    assert_non_null(p);
    snprintf(txt, sizeof txt, "%.*s%s%s", (int)(p - GOOD), GOOD, to, p + strlen(from));
    psdrx_config c;
    if (psdrx_config_parse(txt, "cfg", &c, err, sizeof err) == 0)
        fail_msg("accepted: %s", txt);
    if (!strstr(err, msg))
        fail_msg("error \"%s\" does not mention \"%s\"", err, msg);
    assert_true(strncmp(err, "cfg: ", 5) == 0);
}

static void test_errors(void **state)
{
    (void)state;
    expect_error("\"lx_mm\": 9.0, ", "", "missing key \"psd.lx_mm\"");
    expect_error("\"f_mm\": 16.0", "\"f_mm\": \"16\"", "\"lens.f_mm\" must be a number");
    expect_error("\"f_mm\": 16.0", "\"f_mm\": 0", "\"lens.f_mm\" must be positive");
    expect_error("\"f_mm\": 16.0", "\"f_m\": 16.0", "unknown key \"lens.f_m\"");
    expect_error("\"k2\": 0.0", "\"k2\": null", "\"lens.k2\" must be a number");
    expect_error("\"plane\": [0, 0, -2, 5000]", "\"plane\": [0, 0, 5000]", "\"plane\" must be");
    expect_error("\"plane\": [0, 0, -2, 5000]", "\"plane\": [0, 0, 0, 5000]", "non-zero normal");
    expect_error("\"plane\": [0, 0, -2, 5000], ", "", "missing key \"plane\"");
    expect_error("[1, 1.1, 0.9, 1]", "[1, 1.1, \"x\", 1]", "\"electrical.gain\"[2]");
    expect_error("\"psd\": {", "\"psd\": 3, \"x\": {", "section \"psd\" must be an object");
    expect_error("\"lens\"", "\"lenz\"", "missing section \"lens\"");
    expect_error("{\"psd\"", "[{\"psd\"", "invalid JSON");
    expect_error("\"lx_mm\": 9.0", "\"lx_mm\": 1e999", "invalid JSON");
    expect_error("\"lx_mm\": 9.0", "\"lx_mm\": 9.0, \"lx_mm\": 9.0", "invalid JSON");
    expect_error("\"offset\": [0, 1, 2, 3]",
                 "\"offset\": [0, 1, 2, 3], \"noise_floor\": [0, -1, 0, 0]",
                 "noise_floor\"[1] must not be negative");
}

/* the JSON layer (psdrx/json.h over yyjson): duplicates anywhere, strict syntax, positions */
static void test_json_layer(void **state)
{
    (void)state;
    psdrx_config c;
    char err[256];
    const char *dup = "{\"psd\": {\"lx_mm\": 9.0, \"lx_mm\": 8.0, \"ly_mm\": 9.0}}";
    assert_int_equal(psdrx_config_parse(dup, "dup", &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "dup: invalid JSON"));
    assert_non_null(strstr(err, "duplicate object key"));
    const char *two = "{\"psd\": {\"lx_mm\": 9.0},\n \"lens\": {\"f_mm\": NaN}}";
    assert_int_equal(psdrx_config_parse(two, "nan", &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "at line 2 column"));
    const char *comment = "{\"psd\": {\"lx_mm\": 9.0} /* no */}";
    assert_int_equal(psdrx_config_parse(comment, "c", &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "invalid JSON at line 1"));
    /* an integer beyond 64 bits is no integer: the key is reported, nothing wraps */
    char big[1024];
    snprintf(big, sizeof big,
             "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, "
             "\"cy_mm\": 0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -1000], \"electrical\": "
             "{\"gain\": [1, 1, 1, 1], \"offset\": [0, 0, 0, 0]}, \"run\": {\"agents\": "
             "[{\"id\": %s, \"band\": 0}]}}", "18446744073709551616");
    assert_int_equal(psdrx_config_parse(big, "big", &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "run.agents[0].id\" must be an integer"));
}

static void test_load_file_errors(void **state)
{
    (void)state;
    psdrx_config c;
    char err[256];
    assert_int_equal(psdrx_config_load("/nonexistent/psdrx.json", &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/psdrx.json"));
    assert_non_null(strstr(err, "cannot read"));
    /* a directory opens but cannot be read: a clear read error, not a parse error */
    assert_int_equal(psdrx_config_load("/", &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "/: cannot read: read error"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_good), cmocka_unit_test(test_run_section),
                                       cmocka_unit_test(test_errors),
                                       cmocka_unit_test(test_json_layer),
                                       cmocka_unit_test(test_load_file_errors)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}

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
    assert_true(c.run.n_leak_bands == 0); /* absent: no cross-band leakage */
    {
        char t4[1400];
        const char *p = strstr(txt, "\"noise_k\"");
        assert_non_null(p);
        snprintf(t4, sizeof t4, "%.*s\"tone_leak\": [[1, 1e-4], [2e-4, 1], [3e-6, 0.01]], %s",
                 (int)(p - txt), txt, p);
        assert_int_equal(psdrx_config_parse(t4, "run", &c, err, sizeof err), 0);
        assert_true(c.run.n_leak_bands == 2 && c.run.tone_leak[0][1] == 1e-4 &&
                    c.run.tone_leak[1][0] == 2e-4 && c.run.tone_leak[2][1] == 0.01);
        assert_true(c.run.n_gold_leak_bands == 0); /* absent: no Gold leakage floor */
        snprintf(t4, sizeof t4, "%.*s\"gold_leak\": [[1.25e-7, 0, 3e-4], [6e-4, 1, 0]], %s",
                 (int)(p - txt), txt, p);
        assert_int_equal(psdrx_config_parse(t4, "run", &c, err, sizeof err), 0);
        assert_true(c.run.n_gold_leak_bands == 2 && c.run.n_gold_leak_slots == 3 &&
                    c.run.gold_leak[0][0] == 1.25e-7 && c.run.gold_leak[0][2] == 3e-4 &&
                    c.run.gold_leak[1][0] == 6e-4 && c.run.gold_leak[1][1] == 1.0);
    }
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
    expect_error("\"f_mm\": 16.0", "\"f_mm\": 0", "\"lens.f_mm\" must be in 0.1 .. 10000 mm");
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
                 "noise_floor\"[1] must be in 0 .. 1e+20");
    expect_error("\"plane\": [0, 0, -2, 5000], ",
                 "\"plane\": [0, 0, -2, 5000], \"solve\": {\"estimator\": \"median\"}, ",
                 "\"solve.estimator\" must be \"eq12\" or \"ml\"");
    expect_error("\"plane\": [0, 0, -2, 5000], ",
                 "\"plane\": [0, 0, -2, 5000], \"solve\": {\"estimator\": 1}, ",
                 "\"solve.estimator\" must be");
    expect_error("\"plane\": [0, 0, -2, 5000], ",
                 "\"plane\": [0, 0, -2, 5000], \"solve\": {\"estimater\": \"ml\"}, ",
                 "unknown key \"solve.estimater\"");
    expect_error("\"plane\": [0, 0, -2, 5000], ", "\"plane\": [0, 0, -2, 5000], \"solve\": 3, ",
                 "section \"solve\" must be an object");
}

static void test_solve_section(void **state)
{
    (void)state;
    psdrx_config c;
    char err[256], txt[1024];
    const char *p = strstr(GOOD, "\"plane\"");
    assert_int_equal(psdrx_config_parse(GOOD, "good", &c, err, sizeof err), 0);
    assert_int_equal(c.model.estimator, PSDRX_EST_EQ12);
    snprintf(txt, sizeof txt, "%.*s\"solve\": {\"estimator\": \"ml\"}, %s", (int)(p - GOOD), GOOD,
             p);
    assert_int_equal(psdrx_config_parse(txt, "ml", &c, err, sizeof err), 0);
    assert_int_equal(c.model.estimator, PSDRX_EST_ML);
    snprintf(txt, sizeof txt, "%.*s\"solve\": {\"estimator\": \"eq12\"}, %s", (int)(p - GOOD),
             GOOD, p);
    assert_int_equal(psdrx_config_parse(txt, "eq12", &c, err, sizeof err), 0);
    assert_int_equal(c.model.estimator, PSDRX_EST_EQ12);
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

/* every numeric key has a documented range checked at load, the key named in the message */
static void test_ranges(void **state)
{
    (void)state;
    static const char *const cases[][3] = {
        {"\"lx_mm\": 9.0", "\"lx_mm\": 1e308", "key \"psd.lx_mm\" must be in 0.01 .. 1000 mm"},
        {"\"ly_mm\": 9.0", "\"ly_mm\": 0.001", "key \"psd.ly_mm\" must be in"},
        {"\"f_mm\": 16.0", "\"f_mm\": 1e5", "key \"lens.f_mm\" must be in"},
        {"\"cx_mm\": 0.1", "\"cx_mm\": -2000", "key \"lens.cx_mm\" must be in"},
        {"\"cy_mm\": -0.2", "\"cy_mm\": 1e300", "key \"lens.cy_mm\" must be in"},
        {"\"k1\": 0.01", "\"k1\": 1e4", "key \"lens.k1\" must be in -1000 .. 1000"},
        {"\"k2\": 0.0", "\"k2\": -1e300", "key \"lens.k2\" must be in"},
        /* coefficients whose normalisation overflows */
        {"[0, 0, -2, 5000]", "[1e308, 0, 1e308, -1e308]", "key \"plane\"[0] must be in"},
        {"[0, 0, -2, 5000]", "[0, 0, 1, -1e200]", "key \"plane\"[3] must be in"},
        {"[0, 0, -2, 5000]", "[0, 0, 1, -1e8]", "\"plane\" 1e+08 mm from the lens centre"},
        {"[0, 0, -2, 5000]", "[0, 0, 1, 0]", "\"plane\" 0 mm from the lens centre"},
        /* the plane behind the receiver (Z = -2500) and edge-on to every ray */
        {"[0, 0, -2, 5000]", "[0, 0, 1, 2500]", "lies behind the receiver"},
        {"[0, 0, -2, 5000]", "[0, 1, 0, -500]", ""}, /* accepted: a side wall is in view */
        {"[0, 0, -2, 5000]", "[0, 1, -10, -500]", "lies behind the receiver"},
        {"[1, 1.1, 0.9, 1]", "[1, 0, 0.9, 1]", "key \"electrical.gain\"[1] must be in 1e-12"},
        {"[1, 1.1, 0.9, 1]", "[1, 1, -0.9, 1]", "key \"electrical.gain\"[2] must be in"},
        {"[0, 1, 2, 3]", "[0, 1, 2, 1e300]", "key \"electrical.offset\"[3] must be in"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char txt[1024], err[512];
        const char *p = strstr(GOOD, cases[i][0]);
        assert_non_null(p);
        snprintf(txt, sizeof txt, "%.*s%s%s", (int)(p - GOOD), GOOD, cases[i][1],
                 p + strlen(cases[i][0]));
        psdrx_config c;
        int rc = psdrx_config_parse(txt, "cfg", &c, err, sizeof err);
        if (!*cases[i][2]) {
            if (rc)
                fail_msg("case %zu rejected: %s", i, err);
            continue;
        }
        if (rc == 0)
            fail_msg("case %zu accepted: %s", i, cases[i][1]);
        if (!strstr(err, cases[i][2]))
            fail_msg("case %zu: \"%s\" does not say \"%s\"", i, err, cases[i][2]);
    }
    /* the run section: hop_ms 5e-324 (window / hop infinite), gains of the noise band, bands
     * and slots beyond the register map */
    static const char *const run_cases[][2] = {
        {"\"hop_ms\": 5e-324", "key \"run.hop_ms\" must be in 0.0001 .. 60000 ms"},
        {"\"window_ms\": 1e5", "key \"run.window_ms\" must be in"},
        {"\"window_ms\": 10000, \"hop_ms\": 0.0001", "1 .. 1000000 hops"},
        {"\"min_snr_db\": 61", "key \"run.min_snr_db\" must be in -30 .. 60 dB"},
        {"\"noise_k\": [1, 1e7]", "key \"run.noise_k\"[1] must be in 0 .. 1e+06"},
        {"\"tone_leak\": [[1, 0], [0, 1]]", "key \"run.tone_leak\" must be an array of B + 1 rows"},
        {"\"tone_leak\": []", "key \"run.tone_leak\" must be an array of B + 1 rows"},
        {"\"tone_leak\": [[1, 0], [0, 1], [0]]", "\"run.tone_leak\"[2] must be an array of 2 numbers"},
        {"\"tone_leak\": [[1, 0], [0, 0.9], [0, 0]]", "\"run.tone_leak\"[1][1] must be 1"},
        {"\"tone_leak\": [[1, 0.02], [0, 1], [0, 0]]", "\"run.tone_leak\"[0][1] must be a number in 0 .. 0.01"},
        {"\"gold_leak\": []", "key \"run.gold_leak\" must be an array of B rows"},
        {"\"gold_leak\": \"x\"", "key \"run.gold_leak\" must be an array of B rows"},
        {"\"gold_leak\": [[0, 0, 0, 0, 0, 0, 0, 0, 0]]", "key \"run.gold_leak\" must be an array of B rows"},
        {"\"gold_leak\": [[1e-7, 0], [1e-3]]", "\"run.gold_leak\"[1] must be an array of 2 numbers"},
        {"\"gold_leak\": [[1e-7], [-1e-3]]", "\"run.gold_leak\"[1][0] must be a number in 0 .. 1"},
        {"\"gold_leak\": [[1e-7], [true]]", "\"run.gold_leak\"[1][0] must be a number in 0 .. 1"},
        {"\"tone_leak\": [[1, -1e-9], [0, 1], [0, 0]]", "\"run.tone_leak\"[0][1] must be a number in 0 .. 0.01"},
        {"\"tone_leak\": [[1, 0], [0, 1], [0, \"x\"]]", "\"run.tone_leak\"[2][1] must be a number in 0 .. 0.01"},
        {"\"agents\": [{\"id\": 1, \"band\": 7}]", "\"run.agents[0].band\" must be an integer in 0 .. 4"},
        {"\"agents\": [{\"id\": 1, \"gold_slot\": 4, \"gold_code\": 1}]",
         "\"run.agents[0].gold_slot\" must be an integer in 0 .. 3"},
    };
    for (size_t i = 0; i < sizeof run_cases / sizeof run_cases[0]; i++) {
        char txt[1024], err[512];
        int has_agents = strstr(run_cases[i][0], "agents") != NULL;
        snprintf(txt, sizeof txt,
                 "{\"psd\": {\"lx_mm\": 9, \"ly_mm\": 9}, \"lens\": {\"f_mm\": 16, \"cx_mm\": 0, "
                 "\"cy_mm\": 0, \"k1\": 0, \"k2\": 0}, \"plane\": [0, 0, 1, -1000], \"electrical\": "
                 "{\"gain\": [1, 1, 1, 1], \"offset\": [0, 0, 0, 0]}, \"run\": {%s%s}}",
                 run_cases[i][0], has_agents ? "" : ", \"agents\": [{\"id\": 1, \"band\": 0}]");
        psdrx_config c;
        if (psdrx_config_parse(txt, "cfg", &c, err, sizeof err) == 0)
            fail_msg("run case %zu accepted", i);
        if (!strstr(err, run_cases[i][1]))
            fail_msg("run case %zu: \"%s\" does not say \"%s\"", i, err, run_cases[i][1]);
    }
}

/* a duplicate key is named with the position of its second occurrence, at any depth */
static void test_duplicate_key_position(void **state)
{
    (void)state;
    psdrx_config c;
    char err[512];
    const char *dup = "{\"psd\": {\"lx_mm\": 9.0,\n   \"lx_mm\": 8.0, \"ly_mm\": 9.0}}";
    assert_int_equal(psdrx_config_parse(dup, "dup", &c, err, sizeof err), -1);
    if (!strstr(err, "dup: invalid JSON at line 2 column 4: duplicate object key \"lx_mm\""))
        fail_msg("%s", err);
    const char *deep = "{\"a\": {\"x\": 1, \"y\": \"{\\\"z\\\": ,\"}, \"b\": [{\"z\": [1, {}]},\n"
                       "{\"w\": 1, \"z\": 1,\n \"z\": 2}]}";
    assert_int_equal(psdrx_config_parse(deep, "deep", &c, err, sizeof err), -1);
    if (!strstr(err, "at line 3 column 2: duplicate object key \"z\""))
        fail_msg("%s", err);
    /* a large object (sorted path) */
    char big[4096];
    size_t n = (size_t)snprintf(big, sizeof big, "{");
    for (int i = 0; i < 40; i++)
        n += (size_t)snprintf(big + n, sizeof big - n, "\"k%d\": %d, ", i, i);
    snprintf(big + n, sizeof big - n, "\"k17\": 0}");
    assert_int_equal(psdrx_config_parse(big, "big", &c, err, sizeof err), -1);
    char want[64];
    snprintf(want, sizeof want, "line 1 column %zu: duplicate object key \"k17\"", n + 1);
    if (!strstr(err, want))
        fail_msg("%s (want %s)", err, want);
}

/* a missing file says so without a position; /dev/zero ends at the size limit, fast */
static void test_file_bounds(void **state)
{
    (void)state;
    psdrx_config c;
    char err[512];
    assert_int_equal(psdrx_config_load("/nonexistent/psdrx.json", &c, err, sizeof err), -1);
    assert_string_equal(err, "/nonexistent/psdrx.json: cannot read: No such file or directory");
    assert_int_equal(psdrx_config_load("/dev/zero", &c, err, sizeof err), -1);
    assert_string_equal(err, "/dev/zero: cannot read: larger than 16777216 bytes (the limit for "
                             "a JSON file)");
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_good), cmocka_unit_test(test_run_section),
                                       cmocka_unit_test(test_errors), cmocka_unit_test(test_solve_section),
                                       cmocka_unit_test(test_json_layer),
                                       cmocka_unit_test(test_load_file_errors),
                                       cmocka_unit_test(test_ranges),
                                       cmocka_unit_test(test_duplicate_key_position),
                                       cmocka_unit_test(test_file_bounds)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}

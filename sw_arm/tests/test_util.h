/* Helpers shared by the cmocka tests; include after <cmocka.h> (and <yyjson.h> for the JSON
 * helpers). */
#ifndef PSDRX_TEST_UTIL_H
#define PSDRX_TEST_UTIL_H

#ifdef YYJSON_H
/* the JSON file at path, or the test fails naming it */
static inline yyjson_doc *test_load_json(const char *path)
{
    yyjson_read_err je;
    yyjson_doc *r = yyjson_read_file(path, 0, NULL, &je);
    if (!r)
        fail_msg("cannot load %s: %s", path, je.msg);
    return r;
}

/* for each element v (index i) of the array arr */
#define ARR_FOREACH(arr, i, v)                                                                   \
    for (yyjson_arr_iter it_##v = yyjson_arr_iter_with(arr);                                    \
         (i = it_##v.idx, v = yyjson_arr_iter_next(&it_##v)) != NULL;)
#endif

/* electrode amplitudes [X1, X2, Y1, Y2] of a spot at (x, y) mm of total amplitude amp on the
 * 9 mm sensor: the bilinear corner model of docs/architecture.md */
static inline void test_split(double x, double y, double amp, double v[4])
{
    double u = 2 * x / 9.0, w = 2 * y / 9.0;
    v[0] = amp / 4 * (1 - u) * (1 - w);
    v[1] = amp / 4 * (1 + u) * (1 + w);
    v[2] = amp / 4 * (1 + u) * (1 - w);
    v[3] = amp / 4 * (1 - u) * (1 + w);
}

#endif

/* Time recursion of psdrx.hw.tone.iir_bank (the band-pass bank of hdl/tone/psdrx_iir_bank.v),
 * compiled by psdrx.hw.native into build/native and called through ctypes.
 *
 * numpy cannot vectorise this recursion over time (every sample needs the previous one's
 * quantised and clamped states), and a Python loop over samples costs ~0.45 ms per decimated
 * sample; this loop runs over time outside and over sections x bands x lanes inside, with the
 * same int64 arithmetic as the numpy reference (products and sums wrap like numpy's int64:
 * they are formed in uint64).  Word-for-word equality with the reference is tested in
 * sim/tests/test_tone_model.py.
 *
 * Layouts (C order, int64): xd (m, nl); coef (nbt, nsec, 4) = alpha, beta, g1, g2;
 * s1, s2 (nsec, nbt, nl) updated in place; y (m, nbt, nl); ovf (m, nl) uint8.
 */
#include <stdint.h>

static inline int64_t wrap_mac3(int64_t a, int64_t x, int64_t b, int64_t u, int64_t c, int64_t v,
                                int neg_b)
{
    uint64_t r = (uint64_t)a * (uint64_t)x;
    uint64_t t = (uint64_t)b * (uint64_t)u;
    r = neg_b ? r - t : r + t;
    r += (uint64_t)c * (uint64_t)v;
    return (int64_t)r;
}

/* quant_state: truncation toward zero when -lim <= acc < lim, else rounding half away */
static inline int64_t quant(int64_t acc, int cfrac, int64_t lim, int64_t half)
{
    if (cfrac == 0)
        return acc;
    if (acc >= -lim && acc < lim)
        return acc < 0 ? -(int64_t)((0 - (uint64_t)acc) >> cfrac) : acc >> cfrac;
    return acc < 0 ? -(int64_t)(((0 - (uint64_t)acc) + (uint64_t)half) >> cfrac)
                   : (int64_t)(((uint64_t)acc + (uint64_t)half) >> cfrac);
}

static inline int64_t round_away(int64_t acc, int s)
{
    if (s == 0)
        return acc;
    uint64_t h = (uint64_t)1 << (s - 1);
    return acc < 0 ? -(int64_t)(((0 - (uint64_t)acc) + h) >> s) : (int64_t)(((uint64_t)acc + h) >> s);
}

int psdrx_iir_bank_run(const int64_t *xd, int64_t m, int64_t nl, int64_t nbt, int64_t nsec,
                       const int64_t *coef, int64_t *s1, int64_t *s2, int64_t *y, uint8_t *ovf,
                       int sw, int dw, int cfrac, int lct_w, int64_t *new1, int64_t *new2)
{
    if (m < 0 || nl < 1 || nbt < 1 || nsec < 1 || sw < 2 || sw > 62 || dw < 2 || dw > sw ||
        cfrac < 0 || cfrac > 62 || lct_w < 0 || cfrac + lct_w > 62)
        return -1;
    const int64_t lo = -((int64_t)1 << (sw - 1)), hi = ((int64_t)1 << (sw - 1)) - 1;
    const int64_t olo = -((int64_t)1 << (dw - 1)), ohi = ((int64_t)1 << (dw - 1)) - 1;
    const int64_t lim = (int64_t)1 << (cfrac + lct_w);
    const int64_t half = cfrac ? (int64_t)1 << (cfrac - 1) : 0;
    const int64_t plane = nbt * nl;             /* one section's states */
    const int64_t *last = s1 + (nsec - 1) * plane;
    for (int64_t t = 0; t < m; t++) {
        int64_t *yt = y + t * plane;
        uint8_t *ot = ovf + t * nl;
        const int64_t *xt = xd + t * nl;
        for (int64_t i = 0; i < plane; i++) {
            int64_t v = round_away(last[i], sw - dw);
            yt[i] = v < olo ? olo : v > ohi ? ohi : v;
        }
        for (int64_t l = 0; l < nl; l++)
            ot[l] = 0;
        for (int64_t s = 0; s < nsec; s++) {
            for (int64_t b = 0; b < nbt; b++) {
                const int64_t *c = coef + (b * nsec + s) * 4;
                const int64_t al = c[0], be = c[1], g1 = c[2], g2 = c[3];
                const int64_t *p1 = s1 + s * plane + b * nl, *p2 = s2 + s * plane + b * nl;
                const int64_t *px = s == 0 ? xt : s1 + (s - 1) * plane + b * nl;
                int64_t *n1 = new1 + s * plane + b * nl, *n2 = new2 + s * plane + b * nl;
                for (int64_t l = 0; l < nl; l++) {
                    int64_t q1 = quant(wrap_mac3(al, p1[l], be, p2[l], g1, px[l], 1), cfrac, lim, half);
                    int64_t q2 = quant(wrap_mac3(be, p1[l], al, p2[l], g2, px[l], 0), cfrac, lim, half);
                    uint8_t o = (q1 < lo) | (q1 > hi) | (q2 < lo) | (q2 > hi);
                    ot[l] |= o;
                    n1[l] = q1 < lo ? lo : q1 > hi ? hi : q1;
                    n2[l] = q2 < lo ? lo : q2 > hi ? hi : q2;
                }
            }
        }
        for (int64_t i = 0; i < nsec * plane; i++) {
            s1[i] = new1[i];
            s2[i] = new2[i];
        }
    }
    return 0;
}

"""Unit and property tests of the Gold-path integer model (sim/psdrx/hw/gold.py).

- the code generator family equals psdrx.gold_codes (n = 9, 10) and the definition in
  docs/architecture.md; every pair of distinct codes has the three-valued periodic
  cross-correlation {-1, -t(n), t(n) - 2} (hypothesis draws the pairs);
- the LFSR stepping the RTL uses (forward, backward, 4-step jump) reproduces the family;
- the peak metrics equal a brute-force definition; the model's transposed all-lag
  correlation equals a direct half-chip correlation with the 2x-upsampled code.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from psdrx import gold_codes as ref
from psdrx.hw import gold as G


def t_of(n):
    return 1 + (1 << ((n + 2) // 2))


def pcorr(a, b):
    return np.array([int(np.dot(a, np.roll(b, -k))) for k in range(a.shape[0])])


@pytest.mark.parametrize("n", [9, 10])
def test_family_matches_reference(n):
    assert np.array_equal(G.family(n), ref.family(n))


@pytest.mark.parametrize("n", [5, 6, 9, 10])
def test_mseq_is_maximal(n):
    for which in (1, 2):
        a = G.mseq(n, which)
        N = (1 << n) - 1
        assert a.shape == (N,) and int(a.sum()) == (N + 1) // 2
        s = 1 - 2 * a.astype(np.int64)
        ac = pcorr(s, s)
        assert ac[0] == N and np.all(ac[1:] == -1)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([5, 6, 9, 10]), st.data())
def test_three_valued_cross_correlation(n, data):
    N = (1 << n) - 1
    i = data.draw(st.integers(0, N + 1))
    j = data.draw(st.integers(0, N + 1).filter(lambda k: k != i))
    r = pcorr(G.code_symbols(n, i), G.code_symbols(n, j))
    assert set(np.unique(r)) <= {-1, -t_of(n), t_of(n) - 2}


def _mask(n, which):
    m = 0
    for j in G.TAPS[n][which - 1]:
        m |= 1 << j
    return m


def _fwd(s, m, n):
    b = bin(s & m).count("1") & 1
    return (s >> 1) | (b << (n - 1))


def _bwd(s, m, n):
    b = (bin(s & (m >> 1)).count("1") ^ (s >> (n - 1))) & 1
    return ((s << 1) | b) & ((1 << n) - 1)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from([5, 6, 9, 10]), st.data())
def test_lfsr_steps_reproduce_codes(n, data):
    """The RTL's generator: v jumped k steps from all-ones, bit 0 = current chip; stepping
    back from chip m walks m, m-1, ...; the result equals code k of the family."""
    N = (1 << n) - 1
    k = data.draw(st.integers(0, N - 1))
    m = data.draw(st.integers(0, N - 1))
    m1, m2 = _mask(n, 1), _mask(n, 2)
    u = (1 << n) - 1
    v = (1 << n) - 1
    for _ in range(k):
        v = _fwd(v, m2, n)
    bits = []
    for _ in range(N):
        bits.append((u & 1) ^ (v & 1))
        u, v = _fwd(u, m1, n), _fwd(v, m2, n)
    assert np.array_equal(np.array(bits, dtype=np.uint8), G.code_bits(n, k))
    for _ in range(m):
        u, v = _fwd(u, m1, n), _fwd(v, m2, n)
    code = G.code_bits(n, k)
    for step in range(N):
        assert (u & 1) ^ (v & 1) == code[(m - step) % N]
        u, v = _bwd(u, m1, n), _bwd(v, m2, n)


@settings(max_examples=50, deadline=None)
@given(st.integers(6, 80).map(lambda h: 2 * h), st.data())
def test_peak_metrics_brute_force(L2, data):
    P = np.array(data.draw(st.lists(st.integers(0, 50), min_size=L2, max_size=L2)),
                 dtype=np.int64)
    t1, M1, S, total = G.peak_metrics(P)
    assert M1 == P.max() and t1 == min(np.flatnonzero(P == P.max()))
    far = [P[k] for k in range(L2) if min(abs(k - t1), L2 - abs(k - t1)) > 2]
    assert S == (max(far) if far else 0) and total == P.sum()


def _brute(P):
    L2 = P.shape[0]
    t1 = int(min(np.flatnonzero(P == P.max())))
    far = [int(P[k]) for k in range(L2) if min(abs(k - t1), L2 - abs(k - t1)) > 2]
    return t1, int(P[t1]), (max(far) if far else 0), int(P.sum())


@st.composite
def _powers(draw):
    """Lag powers (2N,) for odd N >= 5 with many ties (small values) and the peak pushed to
    the wrap-around lags (0, 1, 2N-2, 2N-1) or next to them in a good share of examples."""
    N = draw(st.sampled_from([5, 7, 9, 15, 31, 63]))
    top = draw(st.sampled_from([1, 3, 8, 1000, (1 << 36) - 1]))
    P = np.array(draw(st.lists(st.integers(0, top), min_size=2 * N, max_size=2 * N)),
                 dtype=np.int64)
    where = draw(st.sampled_from(["none", "wrap", "near", "pair"]))
    if where != "none":
        k = draw(st.sampled_from([0, 1, 2, 3, 2 * N - 3, 2 * N - 2, 2 * N - 1]))
        P[k] = top
        if where == "near":
            P[(k + draw(st.sampled_from([-3, -2, -1, 1, 2, 3]))) % (2 * N)] = top
        if where == "pair":
            P[(k + 1) % (2 * N)] = top
            P[(k + 2 * N - 1) % (2 * N)] = top
    return P


@settings(max_examples=3000, deadline=None)
@given(_powers())
def test_two_pass_peak_equals_brute_force(P):
    """The RTL's peak detector (pass 1: first argmax and sum; pass 2: the masked maximum)
    gives the brute-force tau1 / M1 / S / SUM, ties and wrap-around included."""
    assert G.peak_metrics(P) == _brute(P)


@pytest.mark.parametrize("N", [5, 7, 31, 63, 511, 1023])
def test_pass2_zone_is_the_circular_neighbourhood(N):
    """For every peak lag the RTL's pass-2 mask (l1 - 1, l1, l1 + 1 per parity with the
    parity enables, wrap-around modulo N) is exactly the set of half-chip lags within
    circular distance 2 of tau1 (modulo 2N)."""
    L2 = 2 * N
    for t1 in range(L2):
        got = {2 * l + phi for phi, l in G.pass2_excluded(t1, N)}
        want = {k for k in range(L2) if min(abs(k - t1), L2 - abs(k - t1)) <= 2}
        assert got == want, (N, t1, sorted(got), sorted(want))


@pytest.mark.parametrize("N", [5, 7, 31])
def test_two_pass_exhaustive_small_values(N):
    """Every argmax position and every neighbour pattern: a peak at each lag, second peaks
    of both parities right next to and two lags away from it (ties of the peak included)."""
    rng = np.random.default_rng(N)
    for t in range(2 * N):
        for d in range(-4, 5):
            for v in (1, 2, 3):
                P = rng.integers(0, 2, size=2 * N)
                P[t] = 3
                P[(t + d) % (2 * N)] = v
                assert G.peak_metrics(P) == _brute(P), (t, d, v, P)


@pytest.mark.parametrize("n", [5, 6])
def test_transposed_equals_upsampled_correlation(n):
    """A_phi[l] = sum_m c[m-l] y[2m+phi] is the half-chip correlation of y with the code
    upsampled by two at lag tau = 2l+phi over full-carrier windows."""
    N = G.length(n)
    rng = np.random.default_rng(n)
    y = rng.integers(-128, 128, size=(2 * N, 2))
    w = rng.integers(-1000, 1000, size=(2 * N, 4, 2))
    cfg = G.Config(n=n, codes=(3, 0, 1, 2), acq_shift=0)
    res = G.correlate_period(y, w, cfg)
    c = G.code_symbols(n, 3)
    P = np.zeros(2 * N, dtype=np.int64)
    for tau in range(2 * N):
        l, ph = tau >> 1, tau & 1
        A = sum(c[(m - l) % N] * y[2 * m + ph] for m in range(N))
        P[tau] = A[0] ** 2 + A[1] ** 2
    t1, M1, S, total = G.peak_metrics(P)
    s0 = res.slots[0]
    assert (s0.lag, s0.peak, s0.second, s0.total) == (t1, M1, S, total)


def test_front_end_dc_cancels_over_windows():
    """A constant DC input gives exactly zero full-period windows w (the LO sums to zero over
    a carrier period) before the DC estimate exists and after it settles; only the window
    straddling the DC-estimate step (first block boundary) sees the step."""
    p = G.Params(sph=8, dc_log2=6, fe_shift=0, nmax=5)
    x = np.full((64 * 8, 4), 25, dtype=np.int64)
    h = G.front_end(x, p).h
    w = G.windows(h)
    assert np.any(h[:8] != 0)
    assert np.all(w[1:8] == 0) and np.all(w[9:] == 0)


def test_bad_inputs_raise():
    p = G.Params(sph=8, nmax=5)
    with pytest.raises(ValueError):
        G.Config(n=9).check(p)
    with pytest.raises(ValueError):
        G.Config(n=5, codes=(0, 1, 2, 33)).check(p)
    with pytest.raises(ValueError):
        G.front_end(np.zeros((10, 3)), p)
    with pytest.raises(ValueError):
        G.Params(sph=7)


@pytest.mark.parametrize("n", [5, 9, 10])
def test_cached_correlation_equals_direct_int64(n):
    """correlate_period (cached float32 circulant product) against the direct int64
    definition A_phi[l] = sum_m c[(m - l) mod N] y[2m + phi], word for word, at the
    acquisition word's extremes (-128 / 127 everywhere: the largest sums) and on random
    words, then peak metrics, electrode words and magnitudes of every slot."""
    N = G.length(n)
    rng = np.random.default_rng(n)
    codes = (0, 3, N, N + 1)
    cfg = G.Config(n=n, codes=codes, enable=(True,) * 4)
    for y in (np.full((2 * N, 2), -128), np.full((2 * N, 2), 127),
              rng.integers(-128, 128, size=(2 * N, 2))):
        w = rng.integers(-(1 << 16), 1 << 16, size=(2 * N, 4, 2))
        got = G.correlate_period(y, w, cfg)
        for k, sl in zip(codes, got.slots):
            sym = G.code_symbols(n, k)
            M = sym[(np.arange(N)[None, :] - np.arange(N)[:, None]) % N]
            A = np.einsum("lm,mpq->lpq", M, y.reshape(N, 2, 2))
            P = (A[..., 0] ** 2 + A[..., 1] ** 2).reshape(2 * N)
            t1, M1, S, tot = G.peak_metrics(P)
            assert (sl.lag, sl.peak, sl.second, sl.total) == (t1, M1, S, tot)
            E = np.einsum("m,mcq->cq", M[t1 >> 1], w.reshape(N, 2, 4, 2)[:, t1 & 1])
            assert np.array_equal(sl.e_iq, E)
    # wider than the acquisition word: the int64 path, still exact
    y = np.full((2 * N, 2), 1 << 20)
    y[::3] *= -1
    sl = G.correlate_period(y, np.zeros((2 * N, 4, 2), dtype=np.int64), cfg).slots[0]
    sym = G.code_symbols(n, 0)
    M = sym[(np.arange(N)[None, :] - np.arange(N)[:, None]) % N]
    A = np.einsum("lm,mpq->lpq", M, y.reshape(N, 2, 2))
    assert sl.peak == int((A[..., 0] ** 2 + A[..., 1] ** 2).max())


# ------------------------------------------------------------------ channel sum and first moment
def _ramp_record(n, sph, beta, offset, phase=0.0, periods=3):
    """One agent whose amplitude grows linearly over every code period, a(u) = 1 + beta u
    (u in [-1/2, 1/2) over the period, emitter time), on 4 channels with unequal splits."""
    N = G.length(n)
    x = G.synth_bpsk(periods * 2 * sph * N, sph, [dict(n=n, index=3, amp=(1.0, 1.0, 1.0, 1.0),
                                                        offset=offset, phase=phase)],
                     dc=(0, 0, 0, 0), clip=False).astype(float)
    i = np.arange(x.shape[0])
    u = ((i / (2 * sph) + offset) % N) / N - 0.5          # position in the code period
    return np.rint(x * (400.0 * (1.0 + beta * u))[:, None] * np.array([1.0, 0.7, 0.5, 0.9])
                   ).astype(np.int64)


def test_moments_are_the_channel_sum_and_its_first_moment():
    p = G.Params(nch=4, nslots=1, nmax=9, sph=20)
    cfg = G.Config(n=9, codes=(3,), enable=(True,), acq_shift=4)
    res = G.run(_ramp_record(9, 20, 0.6, 100.0), p, cfg)
    assert res
    for r in res:
        sl = r.slots[0]
        si, sq, mi, mq = sl.moments
        assert (si, sq) == tuple(int(v) for v in sl.e_iq.sum(axis=0))
        assert abs(si) + abs(sq) > 0 and mi != 0


@pytest.mark.parametrize("beta, offset", [(0.6, 0.0), (-0.5, 0.0), (0.4, 0.1), (0.0, 0.3)])
def test_gold_dt_is_the_centroid_of_the_chip_weights(beta, offset):
    """An agent whose amplitude ramps by beta over each code period (the code periods on the
    PL's, a sub-chip offset): dt from the slot's SUM and HALF words is the amplitude-weighted
    centroid of the samples the peak parity's windows cover (half chips phi1 - 1 .. 2N + phi1
    - 2 of the period) minus the period's centre, within 0.3 % of the period (beta T / 12 =
    5 % of it for beta = 0.6)."""
    from psdrx.calib import gold_dt
    sph, n = 20, 9
    N = G.length(n)
    T = 2 * sph * N / 10e6
    p = G.Params(nch=4, nslots=1, nmax=9, sph=sph)
    cfg = G.Config(n=9, codes=(3,), enable=(True,), acq_shift=4)
    res = G.run(_ramp_record(n, sph, beta, offset), p, cfg)
    for r in res[:2]:
        sl = r.slots[0]
        dt = gold_dt(*sl.moments, sl.lag, N, sph / 10e6)
        ph = sl.lag & 1
        i = np.arange((r.g0 + ph - 1) * sph, (r.g0 + 2 * N + ph - 1) * sph)
        u = ((i / (2 * sph) + offset) % N) / N - 0.5
        a = 1.0 + beta * u
        tc = np.sum((i - (r.g0 + N) * sph) * a) / np.sum(a) / 10e6
        assert abs(dt - tc) < 0.003 * T, (dt, tc, T)


# ------------------------------------------------------------------ half-chip grid (GOLD_GRID)

def _key(r):
    return (r.seq, r.g0, r.flags, r.grid, tuple(
        (s.lag, s.peak, s.second, s.total, s.ratio_ps, s.ratio_pm, s.detect, s.mag, s.moments,
         s.nb_even, s.nb_odd) for s in r.slots))


def test_grid_drops_are_deleted_samples():
    """The grid's drops are the same as taking those samples out of the input: the period-
    by-period model with no drop equals the whole-record one, and with drops equals the
    whole-record model on the input with the dropped samples deleted."""
    p = G.Params(sph=8, nmax=5, dc_log2=6, fe_shift=4)
    cfg = G.Config(n=5, codes=(1, 0, 2, 3), acq_shift=6)
    per = 2 * 31 * p.sph
    x = G.synth_bpsk(7 * per + 60, p.sph, [dict(n=5, index=1, amp=(300, 200, 100, 50),
                                               offset=3.3, phase=0.4, ppm=2000)],
                     sigma=20, seed=3)
    assert [_key(r) for r in G.run(x, p, cfg)] == [_key(r) for r in G.run(x, p, cfg, drops={})]
    drops = {1: 5, 2: 0, 3: 7, 5: 1}
    keep = np.ones(x.shape[0], dtype=bool)
    start = 0
    for r in range(1, 7):
        start += per
        k = drops.get(r, 0)
        keep[start:start + k] = False
        start += k
    a = G.run(x, p, cfg, drops=drops)
    b = G.run(x[keep], p, cfg)
    assert len(a) == len(b) >= 6
    assert [r.grid for r in a][:6] == [0, 5, 5, 4, 4, 5]
    assert [r.slipped for r in a][:6] == [0, 5, 5, 12, 12, 13]
    for u, v in zip(a, b):
        assert _key(u)[:3] + _key(u)[4:] == _key(v)[:3] + _key(v)[4:]


@pytest.mark.parametrize("N", [31, 63])
def test_neighbours_are_the_masked_lags_of_the_other_parity(N):
    """TRACK_EVEN / TRACK_ODD: the powers at tau1 -+ 1 by the parity of their chip lag, which
    are the lags pass 2 masks in the other parity; psdrx.calib.grid_neighbours tells early
    from late, except at tau1 = 0 and 2N - 1 (both even)."""
    from psdrx import calib
    rng = np.random.default_rng(N)
    P = rng.integers(1, 1 << 30, size=2 * N)
    for t1 in range(2 * N):
        ev, od = G.neighbours(P, t1)
        other = sorted(l for phi, l in G.pass2_excluded(t1, N) if phi != (t1 & 1))
        assert sorted(2 * l + (1 - (t1 & 1)) for l in other) == \
            sorted(((t1 - 1) % (2 * N), (t1 + 1) % (2 * N)))
        el = calib.grid_neighbours(ev, od, t1, N)
        if t1 in (0, 2 * N - 1):
            assert el is None and od == 0
        else:
            assert el == (int(P[(t1 - 1) % (2 * N)]), int(P[(t1 + 1) % (2 * N)]))


@pytest.mark.parametrize("ppm,offset", [(-300.0, 7.31), (250.0, 12.77), (0.0, 4.6)])
def test_grid_tracker_aligns_the_grid_with_the_chips(ppm, offset):
    """psdrx run's tracking loop (psdrx.calib.GridTracker) closed around the model: from a
    random sub-chip offset and with the clock offset's drift, the discriminator goes to 0
    (the chip edges on the half-chip grid) and the slot's magnitudes grow to what a chip-
    aligned code gives."""
    from psdrx import calib
    p = G.Params(nmax=5)
    cfg = G.Config(n=5, codes=(4, 0, 1, 2), acq_shift=8)
    per = 2 * 31 * p.sph
    x = G.synth_bpsk(40 * per, p.sph, [dict(n=5, index=4, amp=(900, 700, 500, 800),
                                           offset=offset, phase=0.0, ppm=ppm)],
                     sigma=5.0, seed=1)
    tr = calib.GridTracker(p.sph)
    res = G.run(x, p, cfg, tracker=tr.model_tracker())
    fixed = G.run(x, p, cfg)
    D = []
    for r in res:
        s = r.slots[0]
        el = calib.grid_neighbours(s.nb_even, s.nb_odd, s.lag, 31)
        D.append(calib.grid_offset(*el) if el else 0.0)
    assert max(abs(d) for d in D[-15:]) < 0.06, D
    assert sum(r.slipped for r in res[-1:]) > 0
    aligned = np.mean([sum(r.slots[0].mag) for r in res[-15:]])
    chip = G.synth_bpsk(3 * per, p.sph, [dict(n=5, index=4, amp=(900, 700, 500, 800),
                                              offset=0.0, phase=0.0)], sigma=5.0, seed=1)
    ideal = sum(G.run(chip, p, cfg)[1].slots[0].mag)
    assert abs(aligned / ideal - 1.0) < 0.02, (aligned, ideal)
    if ppm:
        assert np.mean([sum(r.slots[0].mag) for r in fixed]) < 0.97 * ideal

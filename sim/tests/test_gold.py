"""psdrx.gold_codes: the family of docs/architecture.md is a three-valued Gold family."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from psdrx import gold_codes as gold


def _three_values(n):
    t = gold.t_of(n)
    return {-1, -t, t - 2}


@pytest.mark.parametrize("n", [9, 10])
def test_mseq_definition(n):
    N = gold.length(n)
    for which in (1, 2):
        a = gold.mseq(n, which)
        assert a.shape == (N,) and a.dtype == np.uint8
        assert np.all(a[:n] == 1)
        taps = gold.TAPS[n][which - 1]
        ext = np.concatenate([a, a[:n]])
        for k in range(N - n):
            assert ext[k + n] == np.bitwise_xor.reduce(ext[[k + j for j in taps]])
        # m-sequence: two-valued autocorrelation N, -1 and balance (2^(n-1) ones).
        s = 1 - 2 * a.astype(float)
        r = gold.periodic_correlation(s, s)
        assert r[0] == N and np.all(r[1:] == -1)
        assert a.sum() == 2 ** (n - 1)


@pytest.mark.parametrize("n", [9, 10])
def test_family_layout(n):
    N = gold.length(n)
    fam = gold.family(n)
    assert fam.shape == (N + 2, N) and fam.dtype == np.uint8
    u, v = gold.mseq(n, 1), gold.mseq(n, 2)
    assert np.array_equal(fam[N], u) and np.array_equal(fam[N + 1], v)
    for k in (0, 1, 7, N - 1):
        assert np.array_equal(fam[k], u ^ np.roll(v, -k))
        assert np.array_equal(gold.code(n, k), fam[k])
    assert len({row.tobytes() for row in fam}) == N + 2


@pytest.mark.parametrize("n,n_cross", [(9, None), (10, 160)])
def test_three_valued_correlations(n, n_cross):
    """Auto-correlation off-peak and cross-correlation of every pair take only -1, -t, t-2
    (n = 9: every pair of the 513 codes; n = 10: every pair among 160 codes incl. u, v)."""
    fam = gold.family(n).astype(float)
    N = fam.shape[1]
    S = np.fft.fft(1 - 2 * fam, axis=1)
    allowed = np.array(sorted(_three_values(n)))
    auto = np.rint(np.fft.ifft(np.abs(S) ** 2, axis=1).real)
    assert np.all(auto[:, 0] == N)
    assert np.all(np.isin(auto[:, 1:], allowed))
    rng = np.random.default_rng(0)
    idx = np.arange(len(fam)) if n_cross is None else np.r_[
        rng.choice(N, n_cross - 2, replace=False), N, N + 1]
    seen = set()
    for i in idx:
        others = idx[idx > i]
        if others.size == 0:
            continue
        r = np.rint(np.fft.ifft(np.conj(S[i])[None, :] * S[others], axis=1).real)
        assert np.all(np.isin(r, allowed)), f"pair ({i}, ...) has a non-Gold value"
        seen |= set(np.unique(r).astype(int).tolist())
    assert seen == _three_values(n)


def test_t_of_and_bad_arguments():
    assert gold.t_of(9) == 33 and gold.t_of(10) == 65
    with pytest.raises(ValueError):
        gold.family(8)
    with pytest.raises(ValueError):
        gold.mseq(9, 3)
    with pytest.raises(ValueError):
        gold.code(9, 513)
    with pytest.raises(ValueError):
        gold.code(9, -1)


def _env():
    env = dict(os.environ)
    sim = str(Path(gold.__file__).resolve().parents[1])
    env["PYTHONPATH"] = sim + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_cli_prints_family():
    out = subprocess.run([sys.executable, "-m", "psdrx.gold_codes", "9"], check=True,
                         capture_output=True, text=True, env=_env()).stdout.splitlines()
    fam = gold.family(9)
    assert len(out) == 513 and all(len(line) == 511 for line in out)
    assert out[0] == "".join(map(str, fam[0])) and out[-1] == "".join(map(str, fam[-1]))
    bad = subprocess.run([sys.executable, "-m", "psdrx.gold_codes", "11"], capture_output=True,
                         env=_env())
    assert bad.returncode == 2 and b"usage" in bad.stderr

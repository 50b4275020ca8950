"""Gold code family used everywhere in psdrx (docs/architecture.md, "Gold codes"): the one
definition of the LFSR taps, used by the scenario simulator, the float reference receiver and
the bit-exact model of the PL (psdrx.hw.gold).

Preferred pairs:
  n = 9:  p1 = x^9 + x^4 + 1,   p2 = x^9 + x^6 + x^4 + x^3 + 1
  n = 10: p1 = x^10 + x^3 + 1,  p2 = x^10 + x^9 + x^8 + x^6 + x^3 + x^2 + 1
n = 9 and 10 are the product's (PRODUCT_N); n = 5 and 6 are short families the RTL also
supports, used by the fast testbench configurations.
An m-sequence a of p(x) = x^n + sum c_j x^j starts with a[0..n-1] = 1 and continues
a[k+n] = XOR_{j<n, c_j=1} a[k+j]. With u from p1, v from p2 and N = 2^n - 1 the family has
N + 2 codes: index k < N is u[i] ^ v[(i+k) mod N], index N is u, index N+1 is v.
Bit b maps to the BPSK symbol 1 - 2b.

``python -m psdrx.gold_codes N`` prints the family, one code per line as 0/1 characters.
"""

import os
from functools import lru_cache
import sys

import numpy as np

# Exponents j < n with c_j = 1 (j = 0 always) of the preferred pair (p1, p2) per n:
# TAPS[n][which - 1] for polynomial which = 1 or 2.
TAPS = {
    5: ((0, 2), (0, 2, 3, 4)),
    6: ((0, 1), (0, 1, 2, 5)),
    9: ((0, 4), (0, 3, 4, 6)),
    10: ((0, 3), (0, 2, 3, 6, 8, 9)),
}
PRODUCT_N = (9, 10)


def _check_n(n):
    if n not in TAPS:
        raise ValueError(f"Gold codes are defined for n in {sorted(TAPS)}, got n={n!r}")


def length(n):
    """Code length N = 2^n - 1 (chips)."""
    _check_n(n)
    return (1 << n) - 1


def t_of(n):
    """t(n) = 1 + 2^floor((n+2)/2): the three correlation values are -1, -t, t-2."""
    _check_n(n)
    return 1 + (1 << ((n + 2) // 2))


def mseq(n, which):
    """m-sequence of polynomial p1 (which=1) or p2 (which=2): uint8 array (N,) of 0/1."""
    _check_n(n)
    if which not in (1, 2):
        raise ValueError(f"which must be 1 or 2, got {which!r}")
    return _mseq(n, which).copy()


@lru_cache(maxsize=None)
def _mseq(n, which):
    taps = TAPS[n][which - 1]
    N = length(n)
    a = [1] * n + [0] * N              # Python ints: the recursion is serial
    for k in range(N):
        b = 0
        for j in taps:
            b ^= a[k + j]
        a[k + n] = b
    out = np.array(a[:N], dtype=np.uint8)
    out.flags.writeable = False
    return out


def family(n):
    """The whole family: uint8 array (N+2, N) of 0/1 bits, row = code index."""
    u = mseq(n, 1)
    v = mseq(n, 2)
    N = length(n)
    idx = (np.arange(N)[None, :] + np.arange(N)[:, None]) % N
    fam = np.empty((N + 2, N), dtype=np.uint8)
    fam[:N] = u[None, :] ^ v[idx]
    fam[N] = u
    fam[N + 1] = v
    return fam


def code(n, index):
    """Code number `index` (0 <= index < N+2): uint8 array (N,) of 0/1 bits."""
    N = length(n)
    if not (isinstance(index, (int, np.integer)) and 0 <= index < N + 2):
        raise ValueError(f"Gold code index must be an integer in [0, {N + 2}), got {index!r}")
    u = mseq(n, 1)
    if index == N:
        return u
    v = mseq(n, 2)
    if index == N + 1:
        return v
    return u ^ np.roll(v, -int(index))


def symbols(n, index):
    """BPSK symbols (+1/-1, float64 array (N,)) of code `index`: 1 - 2b."""
    return 1.0 - 2.0 * code(n, index).astype(float)


def periodic_correlation(a, b):
    """Periodic cross-correlation of two +-1 sequences: r[k] = sum_i a[i] b[(i+k) mod N]."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.rint(np.fft.ifft(np.conj(np.fft.fft(a)) * np.fft.fft(b)).real).astype(np.int64)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0] not in [str(n) for n in PRODUCT_N]:
        print("usage: python -m psdrx.gold_codes N   (N = 9 or 10)", file=sys.stderr)
        return 2
    fam = family(int(argv[0]))
    text = "\n".join("".join("1" if b else "0" for b in row) for row in fam) + "\n"
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:          # e.g. `make gold-codes N=9 | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Compiled kernels of the bit-exact models: C files next to this module, built with the
system C compiler into build/native/ (``make hw-native``, or on first use) and called through
ctypes.

Why compiled code: the tone path's IIR bank is a recursion over time (each decimated sample
needs the previous one's quantised, clamped states), which numpy cannot vectorise; a Python
loop costs ~0.45 ms of CPU per decimated sample.  Why C and ctypes rather than numba: the
system gcc is already a dependency (sw_arm), ctypes is in the standard library, and the
kernel is 60 lines; numba would add two large wheels (numba, llvmlite) pinned to the numpy
version and a JIT compile in every pytest worker.

psdrx.ccompile builds it (a file name with a hash of the sources and flags, an atomic
rename for parallel test workers).  PSDRX_NATIVE=0 selects the numpy
reference loops instead (the tests compare both).
"""

import ctypes
import os
import sys
from pathlib import Path

import numpy as np

from psdrx import ccompile

HERE = Path(__file__).resolve().parent
SOURCES = ("iir_bank.c",)
CFLAGS = ("-O2", "-std=c11", "-Wall", "-Wextra", "-Werror")
NativeError = ccompile.CompileError
_lib = None


def build_dir() -> Path:
    """build/native of the repository (PSDRX_BUILD overrides build/)."""
    return ccompile.build_root(HERE.parents[2]) / "native"


def build(verbose: bool = False) -> Path:
    """Compile the kernels if the library for the current sources is missing; its path."""
    return ccompile.shared_library(build_dir(), "psdrx_hw", [HERE / s for s in SOURCES], CFLAGS,
                                   verbose=verbose)


def lib():
    """The loaded library, or None when PSDRX_NATIVE=0 (NativeError if it cannot be built)."""
    global _lib
    if os.environ.get("PSDRX_NATIVE", "1") == "0":
        return None
    if _lib is None:
        L = ctypes.CDLL(str(build()))
        i64p = np.ctypeslib.ndpointer(np.int64, flags="C_CONTIGUOUS")
        u8p = np.ctypeslib.ndpointer(np.uint8, flags="C_CONTIGUOUS")
        i64, ci = ctypes.c_int64, ctypes.c_int
        L.psdrx_iir_bank_run.restype = ci
        L.psdrx_iir_bank_run.argtypes = [i64p, i64, i64, i64, i64, i64p, i64p, i64p, i64p, u8p,
                                         ci, ci, ci, ci, i64p, i64p]
        _lib = L
    return _lib


if __name__ == "__main__":
    print(build(verbose="-v" in sys.argv[1:]))

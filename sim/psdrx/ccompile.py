"""Shared libraries built from C sources on first use, for ctypes (standard library only, so
that psdrx-site uses it without importing the model).

The file name carries a hash of the sources and the compiler flags, so an edited source is
never served by a stale library; the library is written to a temporary name and renamed, so
parallel processes (pytest workers, site receivers) may build it at the same time.
"""

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path


class CompileError(RuntimeError):
    pass


def build_root(top: Path) -> Path:
    """The build folder: $PSDRX_BUILD, or build/ under the repository root `top`."""
    root = os.environ.get("PSDRX_BUILD")
    return Path(root) if root else Path(top) / "build"


def library_path(out_dir: Path, stem: str, inputs, cflags) -> Path:
    """<out_dir>/lib<stem>-<hash>.so for the contents of `inputs` (paths) and `cflags`."""
    h = hashlib.sha256()
    for p in inputs:
        h.update(Path(p).read_bytes())
    h.update(" ".join(cflags).encode())
    return Path(out_dir) / f"lib{stem}-{h.hexdigest()[:16]}.so"


def shared_library(out_dir: Path, stem: str, sources, cflags, link=(),
                   verbose: bool = False) -> Path:
    """Compile `sources` with the system C compiler ($CC, cc or gcc) into a shared library
    unless the one for the current inputs exists; its path. `link`: arguments after the
    sources (-l...). CompileError naming a missing source, or with the command and the
    compiler's messages if it fails."""
    sources = [Path(s) for s in sources]
    for s in sources:
        if not s.exists():
            raise CompileError(f"{s} missing: cannot build lib{stem}")
    out = library_path(out_dir, stem, sources, cflags)
    if out.exists():
        return out
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise CompileError(f"no C compiler (cc/gcc) on PATH to build {out.name}")
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=out.name + ".", suffix=".tmp", dir=out.parent)
    os.close(fd)
    cmd = [cc, *cflags, "-shared", "-fPIC", "-o", tmp, *map(str, sources), *link]
    if verbose:
        print(" ".join(cmd))
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        os.unlink(tmp)
        raise CompileError(f"building {out.name} failed ({' '.join(cmd)}):\n{r.stderr}")
    os.replace(tmp, out)
    return out

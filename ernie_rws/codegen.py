"""Compiled NLP functions: CasADi code generation, the system C compiler, a cache on disk.

:func:`compiled_library` returns the path of a shared library holding the NLP's functions (objective,
constraints, their gradient and Jacobian, the Hessian of the Lagrangian) for ``casadi.nlpsol(...,
"ipopt", path)``. The library is generated and compiled on first use and cached under
``ERNIE_RWS_CACHE`` (default ``$XDG_CACHE_HOME/ernie-rws``, else ``~/.cache/ernie-rws``), keyed by a
hash of the serialized NLP (so any change of the formulation, the robot or the configuration gives
another library), the CasADi version and the compiler flags; every process (sweep workers included)
loads it from there. A lock file keeps two processes from compiling the same library at once.

Where no C compiler is found (``CC``, else ``cc``/``gcc``/``clang``), or with ``ERNIE_RWS_COMPILE=0``,
the solver evaluates the same functions on CasADi's virtual machine instead (one line on stderr says
so): the same iterates, about five times slower.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
from filelock import FileLock

from .errors import CompileError

CFLAGS = ("-O1", "-fPIC", "-shared")  # measured: -O1 compiles ~3x faster than -O2 for the same evaluation speed
_warned = False


def cache_dir() -> Path:
    """Where compiled libraries are kept."""
    root = os.environ.get("ERNIE_RWS_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "ernie-rws"


def compiler() -> str | None:
    """The C compiler to use, or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def enabled() -> bool:
    """Whether solvers use compiled libraries: a compiler exists and ``ERNIE_RWS_COMPILE`` is not 0."""
    global _warned
    if os.environ.get("ERNIE_RWS_COMPILE", "1") == "0":
        return False
    if compiler() is None:
        if not _warned:
            print("ernie-rws: no C compiler found (CC, cc, gcc, clang): NLP functions run on CasADi's virtual machine (about 5x slower)",
                  file=sys.stderr)
            _warned = True
        return False
    return True


def library_key(nlp: dict) -> str:
    """Hash of the NLP (serialized), the CasADi version and the compiler flags."""
    F = ca.Function("nlp_key", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
    text = F.serialize() + "|" + ca.__version__ + "|" + " ".join(CFLAGS)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def compiled_library(nlp: dict) -> str:
    """Path of the compiled library of ``nlp`` (a dict with ``x``, ``p``, ``f``, ``g``), built if not cached."""
    key = library_key(nlp)
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"nlp_{key}.so"
    if path.exists():
        return str(path)
    with FileLock(str(folder / f"nlp_{key}.lock")):
        if path.exists():  # another process compiled it while we waited
            return str(path)
        cc = compiler()
        if cc is None:
            raise CompileError("no C compiler found (CC, cc, gcc, clang)")
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            solver = ca.nlpsol("nlp", "ipopt", nlp, {"print_time": False, "ipopt.print_level": 0})
            cwd = os.getcwd()
            try:
                os.chdir(tmp)  # generate_dependencies writes into the working directory
                solver.generate_dependencies("nlp.c")
            finally:
                os.chdir(cwd)
            out = Path(tmp) / "nlp.so"
            proc = subprocess.run([cc, *CFLAGS, str(Path(tmp) / "nlp.c"), "-o", str(out), "-lm"],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                raise CompileError(f"{cc} failed on the generated NLP code:\n{proc.stderr[-2000:]}")
            os.replace(out, path)  # atomic: a reader sees no library or a whole one
    return str(path)

"""Compiled NLP functions: CasADi code generation, the system C compiler, a cache on disk.

:func:`compiled_library` returns the path of a shared library holding the NLP's functions (objective,
constraints, their gradient and Jacobian, the Hessian of the Lagrangian) for ``casadi.nlpsol(...,
"ipopt", path)``. The library is generated and compiled on first use and cached under
``ERNIE_RWS_CACHE`` (default ``$XDG_CACHE_HOME/ernie-rws``, else ``~/.cache/ernie-rws``), keyed by a
hash of the serialized NLP (so any change of the formulation, the robot or the configuration gives
another library), the code that assembles its derivatives, the CasADi version and the compiler flags; every process (sweep workers included)
loads it from there. A lock file keeps two processes from compiling the same library at once.

A solver whose library is not cached yet compiles it in a background process
(:func:`compile_in_background`) and evaluates the same functions on CasADi's virtual machine until it
is there (``ERNIE_RWS_COMPILE=wait`` waits instead). Where no C compiler is found (``CC``, else
``cc``/``gcc``/``clang``), or with ``ERNIE_RWS_COMPILE=0``, the virtual machine is used throughout (one
line on stderr says so). Both give the same iterates; on the virtual machine the NLP functions are 4.8-8.1 times
slower and a cold solve 1.4-2.6 times (`benchmarks/compile.py`, N = 60, 2026-12-24).

The library holds the NLP, its objective and constraints, and the derivatives the NLP carries
(:mod:`~ernie_rws.transcription.assembly`; an NLP without them gets nlpsol's own), :func:`generate_source`.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca

from .errors import CompileError
from .files import cache_dir
from .processes import die_with_parent

CFLAGS = ("-O1", "-fPIC", "-shared")  # measured: -O1 compiles ~3x faster than -O2 for the same evaluation speed
_warned = False
_BACKGROUND: list = []  # background compilations of this process (subprocess.Popen)


@atexit.register
def _stop_background() -> None:
    """At exit, stop unfinished background compilations (they would die with this process anyway) and reap them."""
    for proc in _BACKGROUND:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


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
            print("ernie-rws: no C compiler found (CC, cc, gcc, clang): NLP functions run on CasADi's virtual machine (about 2x slower)",
                  file=sys.stderr)
            _warned = True
        return False
    return True


def nlp_function(nlp: dict) -> ca.Function:
    """The NLP as one function (x, p) -> (f, g)."""
    return ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])


DERIVATIVES = ("grad_f", "jac_g", "hess_lag")  # nlpsol's options for the NLP's own derivative functions
LIBRARY_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")


def nlp_functions(nlp: dict | ca.Function) -> dict[str, ca.Function]:
    """What is serialized, hashed and compiled: the NLP function (``nlp``) and, where the NLP dict
    carries them (``nlp["derivatives"]``, :mod:`~ernie_rws.transcription.assembly`), its derivative
    functions, which ``casadi.nlpsol`` then takes instead of differentiating the NLP itself."""
    if isinstance(nlp, ca.Function):
        return {"nlp": nlp}
    if "nlp" in nlp and isinstance(nlp["nlp"], ca.Function):
        return dict(nlp)
    return {"nlp": nlp_function(nlp), **{k: nlp["derivatives"][k] for k in DERIVATIVES if k in nlp.get("derivatives", {})}}


def derivative_options(nlp: dict | ca.Function) -> dict[str, ca.Function]:
    """The nlpsol options that hand IPOPT the NLP's own derivative functions (none for a bare NLP)."""
    return {k: F for k, F in nlp_functions(nlp).items() if k != "nlp"}


def wait_for_compiler() -> bool:
    """Whether a solver waits for a library the cache lacks (``ERNIE_RWS_COMPILE=wait``) instead of
    compiling it in the background while it solves on the virtual machine."""
    return os.environ.get("ERNIE_RWS_COMPILE", "1") == "wait"


# the assembled derivative functions follow from the NLP's graph (its mapped functions, their inputs, the
# glue) by the code of transcription/assembly.py, and the elastic problem's from those by solve/elastic.py:
# a library's key holds that code's hash, not their serialization (10-20 MB of text for N = 60, 0.3 s)
_PACKAGE = Path(__file__).resolve().parent
DERIVATIVE_CODE = (_PACKAGE / "transcription" / "assembly.py", _PACKAGE / "solve" / "elastic.py")


def library_key(nlp: dict | ca.Function) -> str:
    """Hash of the NLP (serialized), of the code that assembles its derivatives (:data:`DERIVATIVE_CODE`, if it
    carries them), the CasADi version and the compiler flags."""
    functions = nlp_functions(nlp)
    text = functions["nlp"].serialize() + "|" + ca.__version__ + "|" + " ".join(CFLAGS)
    if len(functions) > 1:
        code = b"".join(path.read_bytes() for path in DERIVATIVE_CODE)
        text += "|assembled " + ",".join(sorted(functions)) + " " + hashlib.sha256(code).hexdigest()
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def library_path(key: str) -> Path:
    return cache_dir() / f"nlp_{key}.so"


def cached_library(nlp: dict | ca.Function) -> str | None:
    """The compiled library of ``nlp`` if the cache holds it, else None."""
    path = library_path(library_key(nlp))
    return str(path) if path.exists() else None


def generate_source(nlp: dict | ca.Function, folder: Path, name: str = "nlp.c") -> Path:
    """Write the C of ``nlp``'s library into ``folder``: the NLP function and what ``casadi.nlpsol`` loads
    from a library (:data:`LIBRARY_FUNCTIONS`), the derivatives the NLP carries or else nlpsol's own."""
    functions = nlp_functions(nlp)
    solver = ca.nlpsol("nlp", "ipopt", functions["nlp"],
                       {"print_time": False, "ipopt.print_level": 0, **derivative_options(functions)})
    gen = ca.CodeGenerator(name, {"with_header": False})
    gen.add(functions["nlp"])
    for fn in LIBRARY_FUNCTIONS:
        gen.add(solver.get_function(fn))
    gen.generate(str(folder) + os.sep)
    return Path(folder) / name


def compiled_library(nlp: dict | ca.Function) -> str:
    """Path of the compiled library of ``nlp`` (a dict with ``x``, ``p``, ``f``, ``g`` and optionally
    ``derivatives``, or the functions of :func:`nlp_functions`), generated and compiled here if the cache
    does not hold it."""
    functions = nlp_functions(nlp)
    key = library_key(functions)
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = library_path(key)
    if path.exists():
        return str(path)
    from filelock import FileLock  # here: a solve that loads its library never takes the lock (26 ms of import)

    with FileLock(str(folder / f"nlp_{key}.lock")):
        if path.exists():  # another process compiled it while we waited
            return str(path)
        cc = compiler()
        if cc is None:
            raise CompileError("no C compiler found (CC, cc, gcc, clang)")
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            source = generate_source(functions, Path(tmp))
            out = Path(tmp) / "nlp.so"
            proc = subprocess.run([cc, *CFLAGS, str(source), "-o", str(out), "-lm"],
                                  capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise CompileError(f"{cc} failed on the generated NLP code:\n{proc.stderr[-2000:]}")
            os.replace(out, path)  # atomic: a reader sees no library or a whole one
    return str(path)


def compile_in_background(nlp: dict | ca.Function) -> subprocess.Popen:
    """Compile the library of ``nlp`` in a separate process (``python -m ernie_rws.codegen FILE``), so that
    the caller can solve on the virtual machine meanwhile; the NLP's functions travel serialized. The child exits
    when its parent dies (:func:`~ernie_rws.processes.die_with_parent`); a half-built library never
    reaches the cache (atomic rename)."""
    functions = nlp_functions(nlp)
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=folder, prefix=".nlp-", suffix=".json")
    with os.fdopen(fd, "w") as fh:
        json.dump({k: F.serialize() for k, F in functions.items()}, fh)
    env = {**os.environ, "ERNIE_RWS_CACHE": str(folder), "ERNIE_RWS_PARENT": str(os.getpid())}
    with open(folder / f"nlp_{library_key(functions)}.log", "w") as log:  # the compiler's complaints, if any
        proc = subprocess.Popen([sys.executable, "-m", "ernie_rws.codegen", name], env=env,
                                stdout=subprocess.DEVNULL, stderr=log)
    _BACKGROUND.append(proc)  # kept (and reaped) here, never garbage-collected while running
    _BACKGROUND[:] = [p for p in _BACKGROUND if p is proc or p.poll() is None]
    return proc


def finish_background() -> None:
    """Wait for this process's unfinished background compilations (one line on stderr says so), so that
    the next process finds their libraries in the cache; a one-off command calls it before it exits,
    since at exit the compilations are stopped."""
    running = [proc for proc in _BACKGROUND if proc.poll() is None]
    if running:
        print("ernie-rws: finishing the compiled library of this problem for the next run (ERNIE_RWS_COMPILE=0: never compile)",
              file=sys.stderr, flush=True)
        for proc in running:
            proc.wait()


def main(argv: list[str] | None = None) -> int:
    """Compile the serialized NLP functions in the file ``argv[0]`` into the cache, then delete the file."""
    path = Path((sys.argv[1:] if argv is None else argv)[0])
    if "ERNIE_RWS_PARENT" in os.environ:
        die_with_parent(int(os.environ["ERNIE_RWS_PARENT"]))
    try:
        functions = {k: ca.Function.deserialize(text) for k, text in json.loads(path.read_text()).items()}
        print(compiled_library(functions))
    finally:
        path.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

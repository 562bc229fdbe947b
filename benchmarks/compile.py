"""Benchmark: what the compiled NLP library costs to build, and what it saves in a solve.

Per problem structure (the base biped, the 10 kg point mass and the 10 kg wheel at v* = 0.18) and per
derivative mode of the per-waypoint functions:

- ``fwd-over-rev``: CasADi's default, forward-over-reverse Hessians and forward Jacobians (before);
- ``rev-only``: :data:`ernie_rws.transcription.problem.DERIVATIVE_OPTIONS` (the default now);

it prints the generated C of each NLP function (MB), the C compiler's CPU time for the whole library
at each optimisation level of :data:`LEVELS` (seconds of one core, the compiler's own user + system
time), and one cold solve's CPU time and iterations on each compiled library against CasADi's virtual
machine.

    python benchmarks/compile.py [--N 60] [--cases wheel] [--modes rev-only] [--no-solve]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

from ernie_rws import codegen
from ernie_rws import solve as solve_module
from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.solve import model_of
from ernie_rws.studies.markdown import markdown_table
from ernie_rws.transcription import problem

CASES = {
    "base": dict(robot="base"),
    "point-mass": dict(robot="point-mass", added_mass=10.0),
    "wheel": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0),
}
MODES = {"fwd-over-rev": {}, "rev-only": problem.DERIVATIVE_OPTIONS}
FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
LEVELS = ("-O0", "-Og", "-O1")  # codegen.CFLAGS uses one of them


def _compile_seconds(cc: str, source: Path, flags: tuple[str, ...], out: Path) -> float:
    """CPU seconds (user + system) of the C compiler on ``source``."""
    before = os.times()
    subprocess.run([cc, *flags, str(source), "-o", str(out), "-lm"], check=True)
    after = os.times()
    return (after.children_user - before.children_user) + (after.children_system - before.children_system)


def _solve(cfg: ProblemConfig, library: str | None) -> tuple[float, int, bool]:
    solve_module._SOLVERS.clear()
    solver = solve_module.build_solver(cfg, compiled=False)
    if library is not None:  # the same GaitSolver on the compiled library
        solver.library = library
        solver._solvers.clear()
        solver._shared.clear()
    t0 = time.process_time()  # CPU time: the machine's load moves wall time, not this
    result = solver.solve(cfg)
    return time.process_time() - t0, result.iterations, result.success


def bench(name: str, mode: str, N: int, solve: bool, workdir: Path) -> dict:
    problem.DERIVATIVE_OPTIONS = MODES[mode]
    cfg = ProblemConfig(speed=0.18, N=N, **CASES[name])
    robot = model_of(cfg)
    tr = problem.build_transcription(cfg, robot, build_dynamics(robot, None))
    F = codegen.nlp_function(tr.nlp)
    nlp = ca.nlpsol("nlp", "ipopt", F, {"print_time": False, "ipopt.print_level": 0})
    folder = workdir / f"{name}-{mode}"
    folder.mkdir()
    row = {"case": name, "mode": mode, "N": N}
    t0 = time.perf_counter()
    for fn in FUNCTIONS:  # each function alone, for its share of the C
        gen = ca.CodeGenerator(f"{fn}.c", {"with_header": False})
        gen.add(nlp.get_function(fn))
        path = folder / f"{fn}.c"
        gen.generate(str(folder) + os.sep)
        row[fn] = path.stat().st_size / 1e6
    cwd = os.getcwd()
    try:
        os.chdir(folder)
        nlp.generate_dependencies("library.c")  # what codegen.compiled_library compiles
    finally:
        os.chdir(cwd)
    row["generate s"] = time.perf_counter() - t0
    source = folder / "library.c"
    row["C MB"] = source.stat().st_size / 1e6
    cc = codegen.compiler()
    ok = True
    for level in LEVELS:
        lib = folder / f"library{level}.so"
        row[f"cc {level} s"] = _compile_seconds(cc, source, (level, "-fPIC", "-shared"), lib)
        if solve:
            row[f"solve {level} s"], row["iterations"], converged = _solve(cfg, str(lib))
            ok = ok and converged
    if solve:
        row["solve VM s"], it_vm, ok_vm = _solve(cfg, None)
        row["converged"] = ok and ok_vm and it_vm == row["iterations"]
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=60)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    ap.add_argument("--no-solve", action="store_true", help="sizes and compile times only")
    args = ap.parse_args(argv)
    if codegen.compiler() is None:
        print("no C compiler found", file=sys.stderr)
        return 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            for mode in args.modes:
                rows.append(bench(name, mode, args.N, not args.no_solve, Path(tmp)))
                print(rows[-1], file=sys.stderr, flush=True)
    cols = ["case", "mode", "N", *FUNCTIONS, "C MB", "generate s", *[f"cc {lv} s" for lv in LEVELS]]
    if not args.no_solve:
        cols += [*[f"solve {lv} s" for lv in LEVELS], "solve VM s", "iterations", "converged"]  # CPU seconds
    print(f"load average {os.getloadavg()[0]:.2f}, CPU affinity {sorted(os.sched_getaffinity(0))}, CasADi {ca.__version__}")
    print("(function columns: MB of C generated for that function alone; cc: the compiler's CPU seconds for the library)")
    print(markdown_table(cols, [[f"{r[c]:.2f}" if isinstance(r[c], float) else r[c] for c in cols] for r in rows]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

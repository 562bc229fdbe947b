"""The science of issue 20 at N = 60: parametric sensitivities (item 6), relaxations that cost no more
(item 4), Fig. 8's trend under the two rate rules (item 5); writes docs/reproduction/science.md.

    nice -n 19 python benchmarks/science.py optima        # the headline optima (cached gait files)
    nice -n 19 python benchmarks/science.py parametric    # d c_et / d p by multipliers and central differences
    nice -n 19 python benchmarks/science.py relaxations   # lambda_min = 0 and clearance k = 1 from the default's optimum
    nice -n 19 python benchmarks/science.py fig8          # 1 kg and 10 kg wheel and point mass, both rules
    nice -n 19 python benchmarks/science.py codesign      # the 10 kg wheel's best gear ratio (limits following the motor)
    nice -n 19 python benchmarks/science.py radius        # the 10 kg wheel's c_et over its radius (inertia)
    python benchmarks/science.py write                    # docs/reproduction/science.md from the parts' JSON

Gait files and each part's measurements go to ``--out`` (default out/science); every number of the
page comes from them. CPU time is this process's (``time.process_time``), solves one at a time.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from science_report import write

from ernie_rws.config import ProblemConfig
from ernie_rws.model import GRAVITY
from ernie_rws.result import GaitResult, load_gait, save_gait
from ernie_rws.solve import build_solver, solve_gait
from ernie_rws.studies.design.codesign import optimal_ratio
from ernie_rws.studies.design.parametric import finite_difference, parametric_sensitivities
from ernie_rws.studies.paper import case_label
from ernie_rws.studies.relaxations import NAMES as RELAXATION_NAMES
from ernie_rws.studies.relaxations import relaxation_seed, relaxed
from ernie_rws.studies.seed_labels import idle_wheel_seed
from ernie_rws.studies.wheel_energy import energy_breakdown, wheel_rate_peak, wheel_rule_gap
from ernie_rws.transcription.seeds import FEASIBLE

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reproduction" / "science.md"
REGENS = (0.0, 0.5, 1.0)
POINTS = {"optimal gait": {"speed": None}, "d_s/l 1.0": {"speed": None, "step_length": 1.0}}
FIG8_MASSES = (1.0, 10.0)
FIG8_SPEEDS = (0.14, 0.18, 0.22)
RULES = ("trapezoid", "backward-euler")
# the relaxations of science.md's section (issue 20, item 4); h_max raised (item 2) has its own page, benchmarks/hmax.py
SCIENCE_RELAXATIONS = ("lambda_min", "clearance_scale")


def _cpu_solve(config: ProblemConfig, seed=None) -> tuple[GaitResult, float]:
    c0 = time.process_time()
    result = solve_gait(config, seed, wait=True)
    return result, time.process_time() - c0


def _name(config: ProblemConfig) -> str:
    return config.key()


class Gaits:
    """Optima cached as gait files under ``root``, each the best of the seeds it was given; a log of every solve."""

    def __init__(self, root: Path):
        self.root = root / "gaits"
        self.root.mkdir(parents=True, exist_ok=True)
        self.log_path = root / "solves.jsonl"

    def path(self, config: ProblemConfig) -> Path:
        return self.root / f"{_name(config)}.npz"

    def get(self, config: ProblemConfig) -> GaitResult | None:
        return load_gait(self.path(config)) if self.path(config).exists() else None

    def best(self, config: ProblemConfig, seeds: list[tuple[str, object]]) -> GaitResult | None:
        """The cheapest optimum of ``config`` from ``seeds`` (label, seed) and any cached one."""
        best = self.get(config)
        if best is not None:
            return best
        for label, seed in seeds:
            result, cpu = _cpu_solve(config, seed)
            row = {"key": config.key(), "robot": config.robot, "mass": config.added_mass, "eta_neg": config.eta_neg_wheel,
                   "speed": config.speed, "step_length": config.step_length, "rate_rule": config.rate_rule,
                   "lambda_min": config.lambda_min, "clearance_scale": config.clearance_scale, "seed": label,
                   "status": result.status, "optimal": result.is_optimal(), "c_et": result.cost_of_transport,
                   "iterations": result.iterations, "cpu_s": cpu}
            with self.log_path.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"  {case_label(config)} {config.speed} {config.step_length} {config.rate_rule} from {label}: "
                  f"{result.status} c_et {result.cost_of_transport:.6f} ({result.iterations} it, {cpu:.1f} s CPU)", flush=True)
            if result.is_optimal() and (best is None or result.cost_of_transport < best.cost_of_transport):
                best = result
        if best is not None:
            save_gait(best, self.path(config))
        return best


def headline(mass: float, regen: float | None, **kw) -> ProblemConfig:
    if regen is None:
        return ProblemConfig(robot="point-mass", added_mass=mass, **kw)
    return ProblemConfig(robot="wheel", added_mass=mass, eta_neg_wheel=regen, **kw)


def headline_set(gaits: Gaits, mass: float = 10.0, **kw) -> dict[str, GaitResult]:
    """The point mass and the wheels at eta_neg 0, 0.5, 1 (built-in seed; each wheel also from the point
    mass with the wheel idling and from the next-lower regeneration's optimum, as the ordering pass does)."""
    pm_cfg = headline(mass, None, **kw)
    pm = gaits.best(pm_cfg, [("built-in", None)])
    out = {case_label(pm_cfg): pm}
    lower = None
    for regen in REGENS:
        cfg = headline(mass, regen, **kw)
        seeds: list[tuple[str, object]] = [("built-in", None)]
        if pm is not None:
            seeds.append(("idle-wheel", idle_wheel_seed(pm, cfg)))
        if lower is not None and regen < cfg.eta_pos:
            # the same robot's gait, feasible as it is. Not for eta_neg = eta_pos, whose NLP has no wheel slack (no
            # multipliers carry over): measured, that final-relaxation solve from the eta_neg 0.5 optimum ran over 2 min
            seed, _ = relaxation_seed(lower, cfg)
            seeds.append(("lower-regeneration", seed))
        lower = gaits.best(cfg, seeds)
        out[case_label(cfg)] = lower
    return out


def part_optima(gaits: Gaits, out: Path) -> None:
    for point, kw in POINTS.items():
        print(point, flush=True)
        headline_set(gaits, **kw)


def _fmt(x: float, digits: int = 4) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}e}"


PARAMETRIC_POINTS = {**POINTS, "optimal gait, w_i = v_i": {"speed": None, "rate_rule": "backward-euler"}}


def part_parametric(gaits: Gaits, out: Path) -> None:
    rows = []
    for point, kw in PARAMETRIC_POINTS.items():
        for label, result in headline_set(gaits, **kw).items():
            if result is None:
                continue
            c0 = time.process_time()
            sens = parametric_sensitivities(result)
            cpu_sens = time.process_time() - c0
            for name, s in sens.items():
                fd = finite_difference(result, name)
                small = finite_difference(result, name, step=0.1 * fd.step) if abs(fd.derivative / s.derivative - 1) > 1e-5 else None
                rows.append({"fd_small": None if small is None else small.derivative,
                             "fd_small_iterations": None if small is None else list(small.iterations),"point": point, "case": label, "c_et": result.cost_of_transport, "parameter": name,
                             "value": s.value, "derivative": s.derivative, "elasticity": s.elasticity,
                             "fd": fd.derivative, "fd_step": fd.step, "fd_statuses": list(fd.statuses),
                             "fd_iterations": list(fd.iterations), "fd_cpu_s": fd.cpu_seconds, "multiplier_cpu_s": cpu_sens})
                print(f"  {point} {label} {name}: {s.derivative:+.6e} fd {fd.derivative:+.6e} {fd.statuses}", flush=True)
    (out / "parametric.json").write_text(json.dumps(rows, indent=1))


def part_relaxations(gaits: Gaits, out: Path) -> None:
    rows = []
    for point, kw in PARAMETRIC_POINTS.items():
        for label, default in headline_set(gaits, **kw).items():
            if default is None:
                continue
            for parameter in SCIENCE_RELAXATIONS:
                target = relaxed(default.config, parameter)
                independent = gaits.best(target, [("built-in", None)])  # as a chain would find it on its own
                seed, _ = relaxation_seed(default, target)
                c0 = time.process_time()
                seeded = solve_gait(target, seed, wait=True)
                cpu = time.process_time() - c0
                assert seed.start == FEASIBLE
                rows.append({"point": point, "case": label, "relaxation": RELAXATION_NAMES[parameter],
                             "default": default.cost_of_transport,
                             "independent": independent.cost_of_transport if independent is not None else None,
                             "seeded": seeded.cost_of_transport if seeded.is_optimal() else None,
                             "seeded_status": seeded.status, "seeded_iterations": seeded.iterations, "seeded_cpu_s": cpu})
                print(f"  {point} {label} {parameter}: default {default.cost_of_transport:.6f} independent "
                      f"{rows[-1]['independent']} seeded {seeded.cost_of_transport:.6f} {seeded.status}", flush=True)
    (out / "relaxations.json").write_text(json.dumps(rows, indent=1))


def part_fig8(gaits: Gaits, out: Path) -> None:
    rows = []
    for rule in RULES:
        for mass in FIG8_MASSES:
            for speed in FIG8_SPEEDS:
                pm_cfg = headline(mass, None, speed=speed, rate_rule=rule)
                pm = gaits.best(pm_cfg, [("built-in", None)])
                rw_cfg = headline(mass, 1.0, speed=speed, rate_rule=rule)
                seeds: list[tuple[str, object]] = [("built-in", None)]
                if pm is not None:
                    seeds.append(("idle-wheel", idle_wheel_seed(pm, rw_cfg)))
                rw = gaits.best(rw_cfg, seeds)
                for result in (pm, rw):
                    if result is None:
                        continue
                    robot = build_solver(result.config).robot
                    rows.append({"rule": rule, "mass": mass, "speed": speed, "case": case_label(result.config, regeneration=False),
                                 "c_et": result.cost_of_transport, "c_et_by_rule": result.cost_of_transport_by_rule(),
                                 "breakdown": energy_breakdown(result, robot),
                                 "wheel_rate_peak": wheel_rate_peak(result, robot) if result.config.has_wheel else None,
                                 "wheel_rule_gap": wheel_rule_gap(result, robot) if result.config.has_wheel else None,
                                 "weight_distance": result.total_mass * GRAVITY * result.step_length})
    (out / "fig8.json").write_text(json.dumps(rows, indent=1))


CODESIGN_POINTS = {"optimal gait": {"speed": None}, "d_s/l 1.0": {"speed": None, "step_length": 1.0},
                   "optimal gait, w_i = v_i": {"speed": None, "rate_rule": "backward-euler"},
                   "d_s/l 1.0, w_i = v_i": {"speed": None, "step_length": 1.0, "rate_rule": "backward-euler"}}


def part_codesign(gaits: Gaits, out: Path) -> None:
    """The wheel gear ratio minimising c_et (limits following the motor) for the 10 kg eta_neg 1 wheel."""
    rows = []
    for point, kw in CODESIGN_POINTS.items():
        pm = gaits.best(headline(10.0, None, **kw), [("built-in", None)])
        cfg = headline(10.0, 1.0, **kw)
        seeds: list[tuple[str, object]] = [("built-in", None)] + ([("idle-wheel", idle_wheel_seed(pm, cfg))] if pm else [])
        wheel = gaits.best(cfg, seeds)
        c0 = time.process_time()
        search = optimal_ratio(wheel, progress=lambda p, point=point: print(f"  {point} N_r {p.ratio:.2f}: {p.status} c_et "
                                                              f"{p.cost_of_transport:.6f} g {p.slope:+.3e}", flush=True))
        cpu = time.process_time() - c0
        best = search.best
        robot = build_solver(best.result.config, compiled=False).robot
        k = list(robot.actuator_names).index("wheel")
        rows.append({"point": point, "rule": cfg.rate_rule, "pm": pm.cost_of_transport, "pm_by_rule": pm.cost_of_transport_by_rule(),
                     "start": wheel.cost_of_transport, "start_by_rule": wheel.cost_of_transport_by_rule(),
                     "bracketed": search.bracketed, "cpu_s": cpu,
                     "points": [[p.ratio, p.cost_of_transport, p.slope, p.status, p.iterations] for p in search.points],
                     "best_ratio": best.ratio, "best": best.cost_of_transport, "best_by_rule": best.result.cost_of_transport_by_rule(),
                     "best_torque_fraction": float(abs(best.result.u[:, k]).max() / best.result.config.wheel_torque_max),
                     "best_rate": wheel_rate_peak(best.result, robot)})
    (out / "codesign.json").write_text(json.dumps(rows, indent=1))


RADII = (0.05, 0.075, 0.1, 0.15, 0.2)  # [m] the 10 kg wheel's radius (its inertia m_w r^2; N_r 45.5)


def part_radius(gaits: Gaits, out: Path) -> None:
    """c_et of the 10 kg eta_neg 1 wheel over its radius at the optimal gait, each rule: a chain outwards from r = 0.1."""
    rows = []
    for rule in RULES:
        kw = {"speed": None, "rate_rule": rule}
        pm = gaits.best(headline(10.0, None, **kw), [("built-in", None)])
        start = gaits.best(headline(10.0, 1.0, **kw), [("built-in", None)])
        solved = {start.config.wheel_radius: start}
        for chain in ([r for r in RADII if r > 0.1], [r for r in reversed(RADII) if r < 0.1]):
            seed = start
            for radius in chain:
                cfg = start.config.replace(wheel_radius=radius)
                c0 = time.process_time()
                result = build_solver(cfg, compiled=False, wait=True).solve(cfg, seed)
                cpu = time.process_time() - c0
                print(f"  {rule} r {radius}: {result.status} c_et {result.cost_of_transport:.6f} ({result.iterations} it, {cpu:.1f} s)", flush=True)
                if result.is_optimal():
                    solved[radius], seed = result, result
                rows.append({"rule": rule, "radius": radius, "status": result.status, "iterations": result.iterations, "cpu_s": cpu})
        for radius, result in sorted(solved.items()):
            robot = build_solver(result.config, compiled=False).robot
            rows.append({"rule": rule, "radius": radius, "c_et": result.cost_of_transport, "pm": pm.cost_of_transport,
                         "by_rule": result.cost_of_transport_by_rule(), "pm_by_rule": pm.cost_of_transport_by_rule(),
                         "rate": wheel_rate_peak(result, robot)["fraction"]})
    (out / "radius.json").write_text(json.dumps(rows, indent=1))


PARTS = {"optima": part_optima, "parametric": part_parametric, "relaxations": part_relaxations, "fig8": part_fig8, "codesign": part_codesign, "radius": part_radius}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=(*PARTS, "write"))
    ap.add_argument("--out", default=str(ROOT / "out" / "science"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.part == "write":
        print(f"wrote {write(out, DOC)}")
        return 0
    c0 = time.process_time()
    PARTS[args.part](Gaits(out), out)
    print(f"{args.part}: {time.process_time() - c0:.0f} s CPU", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

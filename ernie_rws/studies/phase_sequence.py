"""Which phase sequence a hybrid optimum takes: one single-support phase, or single support then double support.

PROBLEM.md asks for a double-support phase where the optimum has one, or where a study finds it cheaper. For each
case (robot x speed or step length) this study solves the contact-implicit optimum on the paper's grid, then the
hybrid problem (``N_h`` intervals) with each sequence: single support from the contact-implicit optimum, and double
support (``N_d`` intervals, :attr:`~ernie_rws.config.ProblemConfig.double_support`) from it and from the
single-support hybrid optimum; the cheaper converged one is the case's answer. Every gait is a file in one folder
(re-running resumes); :func:`sequence_document` writes the table from those files alone.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..config import ProblemConfig
from ..result import GaitResult, cached_gait, load_gait
from ..solve import refine_gait, solve_gait
from ..verify import single_support_points
from .reporting.markdown import markdown_table, number

ROBOTS = {"point mass": dict(robot="point-mass", added_mass=10.0),
          "wheel, eta_neg 1": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0)}
TARGETS = {"v* 0.18": dict(speed=0.18, step_length=None), "d_s/l 0.6": dict(speed=None, step_length=0.6),
           "d_s/l 1.0": dict(speed=None, step_length=1.0), "d_s/l 1.25": dict(speed=None, step_length=1.25)}
AT_REST = 1e-6  # [m/s, rad/s] the largest speed of a double-support phase that stands still
SOURCE_N, N_H, N_D = 60, 20, 4  # the contact-implicit grid (the paper's), the hybrid grid, the double-support intervals


@dataclass(frozen=True)
class Case:
    robot: str  # a key of ROBOTS
    target: str  # a key of TARGETS

    @property
    def tag(self) -> str:
        return f"{ROBOTS[self.robot]['robot']}-{ROBOTS[self.robot].get('eta_neg_wheel', 1.0):g}_{self.target.replace('* ', '').replace('/', '').replace(' ', '')}"

    def config(self) -> ProblemConfig:
        return ProblemConfig(N=SOURCE_N, **ROBOTS[self.robot], **TARGETS[self.target])


def cases() -> list[Case]:
    return [Case(r, t) for r in ROBOTS for t in TARGETS]


def gait_files(folder: Path, case: Case) -> dict[str, Path]:
    """The case's gait files: the contact-implicit source, the single-support optimum, the double-support one from each seed."""
    return {name: folder / f"{case.tag}_{name}.npz" for name in ("contact-implicit", "single", "double-from-ci", "double-from-single")}


def solve_case(folder: Path, case: Case, progress: Callable[[str], None] | None = None) -> dict[str, GaitResult]:
    """Solve what of ``case`` is not in ``folder`` yet; every gait is saved as soon as it is solved."""
    files = gait_files(folder, case)
    out = {"contact-implicit": cached_gait(files["contact-implicit"], lambda: solve_gait(case.config(), wait=True))}
    src = out["contact-implicit"]
    out["single"] = cached_gait(files["single"], lambda: refine_gait(src, N_H, double_support=0, wait=True))
    out["double-from-ci"] = cached_gait(files["double-from-ci"], lambda: refine_gait(src, N_H, double_support=N_D, wait=True))
    seed = out["single"] if out["single"].is_optimal() else src
    out["double-from-single"] = cached_gait(files["double-from-single"], lambda: refine_gait(seed, N_H, double_support=N_D, wait=True))
    if progress:
        progress(f"{case.robot}, {case.target}: " + ", ".join(f"{k} {g.status} {g.cost_of_transport:.5f}" for k, g in out.items()))
    return out


def run_study(folder: str | Path, run: dict, progress: Callable[[str], None] | None = None) -> None:
    """Solve every case into ``folder`` (resuming); ``run`` (command, commit, date) is kept in its manifest.json for the
    document's header."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "manifest.json").write_text(json.dumps(run, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    for case in cases():
        solve_case(folder, case, progress)


def _cost(g: GaitResult | None) -> float:
    return g.cost_of_transport if g is not None and g.is_optimal() else math.inf


def case_row(case: Case, gaits: dict[str, GaitResult]) -> dict:
    """One row of the table: each sequence's c_et (the double one the cheaper of its two seeds), the double-support
    phase's duration and whether it sits at its shortest (N_d h_min), the sequence kept."""
    single = gaits.get("single")
    doubles = [g for k, g in gaits.items() if k.startswith("double") and g is not None]
    double = min(doubles, key=_cost) if doubles else None
    row = {"robot": case.robot, "target": case.target, "single c_et": _cost(single), "double c_et": _cost(double)}
    if double is not None and double.is_optimal():
        n = single_support_points(double)
        duration = float(double.t[-1] - double.t[n])
        row["double-support duration s"] = duration
        row["at its shortest"] = bool(duration <= double.config.double_support * double.config.h_min * (1 + 1e-6))
        row["at rest"] = bool(abs(double.v[n:]).max() < AT_REST)
    costs = {"single support": row["single c_et"], "double support": row["double c_et"]}
    best = min(costs, key=costs.get)
    row["kept"] = best if math.isfinite(costs[best]) else "none converged"
    if row["kept"] == "single support" and not math.isfinite(row["double c_et"]):
        row["kept"] = "single support (double support did not converge)"
        if double is not None:
            row["double not converged"] = f"{double.status}, c_et {double.cost_of_transport:.4f} at the last iterate"
    if math.isfinite(row["single c_et"]) and math.isfinite(row["double c_et"]):
        row["double / single"] = row["double c_et"] / row["single c_et"]
    return row


def read_rows(folder: str | Path) -> list[dict]:
    """The table's rows from the gait files in ``folder`` (a case with no single-support file is left out)."""
    rows = []
    for case in cases():
        files = gait_files(Path(folder), case)
        if not files["single"].exists():
            continue
        rows.append(case_row(case, {k: load_gait(p) for k, p in files.items() if p.exists() and k != "contact-implicit"}))
    return rows


def _verdict(rows: list[dict]) -> str:
    chosen = [f"{r['robot']} at {r['target']}" for r in rows if r["kept"] == "double support"]
    compared = [r for r in rows if "double / single" in r]
    unconverged = [f"{r['robot']} at {r['target']} ({r['double not converged']})" for r in rows if "double not converged" in r]
    shortest = [r for r in rows if r.get("at its shortest")]
    if chosen:
        text = "Double support is kept at: " + "; ".join(chosen) + "."
    elif compared:
        text = (f"Double support is kept nowhere: in each of the {len(compared)} cases where both sequences converged the "
                f"single-support optimum is the cheaper (double / single {min(r['double / single'] for r in compared):.2f} to "
                f"{max(r['double / single'] for r in compared):.2f}).")
    else:
        text = "No case has converged optima of both sequences, so no comparison is made."
    if unconverged:
        text += " The double-support problem did not converge at: " + "; ".join(unconverged) + "."
    if shortest:
        text += (f" In {len(shortest)} of {sum('at its shortest' in r for r in rows)} double-support optima the phase sits at its "
                 "shortest allowed duration (N_d h_min): the optimum would shorten it further.")
    resting = [r for r in rows if r.get("at rest")]
    if resting:
        text += (f" In {len(resting)} of {sum('at rest' in r for r in rows)} the robot stands still through it (every speed below "
                 f"{AT_REST:g}): the two-foot rigid touchdown takes all its kinetic energy, and the next step starts from rest.")
    return text


def _yes(x) -> str:
    return "-" if x is None else ("yes" if x else "no")


def _cells(row: dict) -> list[str]:
    return [row["robot"], row["target"], number(row["single c_et"]), number(row["double c_et"]), number(row.get("double / single"), ".2f"),
            number(row.get("double-support duration s"), ".4f"), _yes(row.get("at its shortest")), _yes(row.get("at rest")), row["kept"]]


def sequence_document(folder: str | Path, command: str) -> str:
    """The generated page: a header (``command``, and the commit and date of the run in the folder's manifest), the
    table, the sentence the data choose."""
    run = json.loads((Path(folder) / "manifest.json").read_text(encoding="utf-8"))
    rows = read_rows(folder)
    cols = ["robot", "target", "single-support c_et", "double-support c_et", "double / single", "double-support phase [s]",
            "at its shortest", "at rest in it", "kept"]
    lines = [f"*Generated by `{command}` from the gait files of the run `{run['command']}` at commit {run['commit']} on {run['date']}.*",
             "", "# Phase sequence of the hybrid optima: single support, or single then double support", "",
             f"Hybrid transcription, N_h = {N_H} single-support intervals, N_d = {N_D} double-support intervals, seeded by the "
             f"contact-implicit optimum on N = {SOURCE_N} (the double-support sequence also from the single-support hybrid "
             "optimum; the cheaper converged one is shown; '-': no converged optimum). c_et under Simpson's rule along the "
             "collocation polynomials.", "", markdown_table(cols, [_cells(r) for r in rows]), "", _verdict(rows), ""]
    return "\n".join(lines)

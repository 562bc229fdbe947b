"""Why the contact-implicit long steps look cheap (issue 37, item 5): per formulation and step length, the energy
lost at touchdown and the work each rate rule books against the work the dynamics do.

Three formulations of one gait problem, each solved once (the contact-implicit ones from the built-in seed):

- the contact-implicit transcription (N waypoints, backward Euler) with eq. (14)'s trapezoid rate rule, the
  paper's formulation;
- the same transcription optimised under w_i = v_i (``rate_rule="backward-euler"``), the rate at which backward
  Euler moves the joints;
- the hybrid transcription (N_h Hermite-Simpson intervals, a rigid impact), refined from the first one's optimum
  (:func:`~ernie_rws.solve.refine_gait`).

The gaits go into a folder of gait files (:func:`solve_study`: resumable, a file per gait, a refusal of the hybrid
refinement as a JSON file of its message) with a ``manifest.json`` naming the command, commit and date of the run;
:func:`document_text` writes the document from that folder alone, so that the same folder always writes the same
bytes (:func:`check_document` compares them). The numbers come from :mod:`ernie_rws.verify.touchdown` (numeric
Pinocchio, no code of the NLP).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import RATE_RULES, ProblemConfig
from ..errors import SolveError
from ..files import atomic_write
from ..model import model_of
from ..result import GaitResult, cached_gait, load_gait, save_gait
from ..solve import refine_gait, solve_gait
from ..transcription.seeds import pendulum_seed
from ..verify import booked_work, touchdown_energy
from .wheel_energy import touchdown_interval

TRAPEZOID, W_EQUALS_V = RATE_RULES  # eq. (14)'s rule (the paper's) and w_i = v_i
HYBRID = "hybrid"  # Formulation.rule of the hybrid transcription (no rate rule)
MANIFEST = "manifest.json"
CASES: dict[str, dict] = {
    "point-mass": dict(robot="point-mass", added_mass=10.0),
    "wheel-1": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0),
}
STEPS = (0.6, 1.0, 1.25)  # d_s / l [-]


@dataclass(frozen=True)
class Formulation:
    """One formulation of the study: ``rule`` is the contact-implicit rate rule, or :data:`HYBRID`."""

    rule: str
    title: str

    @property
    def hybrid(self) -> bool:
        return self.rule == HYBRID


FORMULATIONS = (Formulation(TRAPEZOID, "contact-implicit, trapezoid rates (the paper's)"),
                Formulation(W_EQUALS_V, "contact-implicit, w_i = v_i"),
                Formulation(HYBRID, "hybrid, refined from the trapezoid optimum"))


@dataclass(frozen=True)
class TouchdownStudy:
    """The study's grid: robot cases (name -> ProblemConfig fields), step lengths d_s / l [-], the contact-implicit
    waypoints ``N`` (the paper's 60) and the hybrid intervals ``N_h``."""

    cases: dict[str, dict] = field(default_factory=lambda: dict(CASES))
    steps: tuple[float, ...] = STEPS
    N: int = 60
    N_h: int = 20

    def config(self, case: str, step: float, rule: str = TRAPEZOID) -> ProblemConfig:
        """The contact-implicit problem of ``case`` at d_s / l = ``step`` optimised under ``rule``."""
        return ProblemConfig(speed=None, step_length=step, N=self.N, rate_rule=rule, **self.cases[case])

    def file_name(self, case: str, step: float, form: Formulation) -> str:
        """The gait file's name (the hybrid grid study's names: ``point-mass_d_sl1.0_ci60.npz``)."""
        tag = {TRAPEZOID: f"ci{self.N}", W_EQUALS_V: f"ci{self.N}-w=v", HYBRID: f"hyb{self.N_h}"}[form.rule]
        return f"{case}_d_sl{step}_{tag}.npz"

    def points(self):
        """(case, step, formulation) of every gait, in the document's order."""
        return [(c, s, f) for c in self.cases for s in self.steps for f in FORMULATIONS]


def refusal_path(path: Path) -> Path:
    """Where a refused hybrid refinement's message is kept, beside the gait file it would have been."""
    return path.with_suffix(".refused.json")


def reused_gait(config: ProblemConfig, folders: list[Path]) -> GaitResult | None:
    """A converged gait of ``config`` (its key) solved from the built-in seed in one of ``folders``, or None."""
    key, builtin = config.key(), pendulum_seed(config, model_of(config)).label
    for folder in folders:
        for path in sorted(Path(folder).glob("*.npz")):
            g = load_gait(path)
            if g.config.key() == key and g.seed == builtin and g.is_optimal():
                return g
    return None


def _source(study: TouchdownStudy, store: Path, case: str, step: float, rule: str, reuse: list[Path]) -> GaitResult:
    def make():
        return reused_gait(study.config(case, step, rule), reuse) or solve_gait(study.config(case, step, rule), wait=True)

    return cached_gait(store / study.file_name(case, step, Formulation(rule, "")), make)


def _refine(study: TouchdownStudy, store: Path, case: str, step: float, source: GaitResult) -> None:
    path = store / study.file_name(case, step, FORMULATIONS[2])
    if path.exists() or refusal_path(path).exists():
        return
    try:
        save_gait(refine_gait(source, study.N_h, wait=True), path)
    except SolveError as exc:  # refine_gait refuses a source whose swing foot carries load
        text = json.dumps({"refused": str(exc)}) + "\n"
        atomic_write(refusal_path(path), lambda fh: fh.write(text))


def solve_study(study: TouchdownStudy, store: str | Path, reuse: list[str | Path] = (), progress: Callable = print) -> int:
    """Solve every gait of ``study`` missing from ``store`` (one at a time; re-running resumes); a contact-implicit
    gait is taken from a file of ``reuse`` whose configuration key matches and that the built-in seed converged to.
    Returns how many gait files were written."""
    store, reuse = Path(store), [Path(r) for r in reuse]
    store.mkdir(parents=True, exist_ok=True)
    before = len(list(store.glob("*.npz"))) + len(list(store.glob("*.refused.json")))
    for case in study.cases:
        for step in study.steps:
            trapezoid = _source(study, store, case, step, TRAPEZOID, reuse)
            progress(f"{case} d_s/l {step}: contact-implicit, trapezoid: {_verdict(trapezoid)}")
            progress(f"{case} d_s/l {step}: contact-implicit, w_i = v_i: "
                     f"{_verdict(_source(study, store, case, step, W_EQUALS_V, reuse))}")
            _refine(study, store, case, step, trapezoid)
            progress(f"{case} d_s/l {step}: hybrid N_h = {study.N_h}: {point_state(study, store, case, step, FORMULATIONS[2])}")
    return len(list(store.glob("*.npz"))) + len(list(store.glob("*.refused.json"))) - before


def _verdict(g: GaitResult) -> str:
    return f"c_et {g.cost_of_transport:.4f}" if g.is_optimal() else f"did not converge ({g.status})"


def write_manifest(store: str | Path, command: str, commit: str, date: str) -> Path:
    """``store/manifest.json``: the command, commit and date of the run that solved the store's gaits."""
    text = json.dumps({"command": command, "commit": commit, "date": date}, indent=1, sort_keys=True) + "\n"
    return atomic_write(Path(store) / MANIFEST, lambda fh: fh.write(text))


def point_state(study: TouchdownStudy, store: Path, case: str, step: float, form: Formulation) -> str:
    """"solved", "did not converge (status)", "refused: ..." or "not solved" of one point of ``store``."""
    path = Path(store) / study.file_name(case, step, form)
    if refusal_path(path).exists():
        return "refused: " + json.loads(refusal_path(path).read_text(encoding="utf-8"))["refused"]
    if not path.exists():
        return "not solved"
    g = load_gait(path)
    return "solved" if g.is_optimal() else f"did not converge ({g.status})"


# -- the figures of one gait ----------------------------------------------------------------------------------
def touchdown_positive_work(result: GaitResult) -> dict[str, float]:
    """A contact-implicit gait's motors' positive work over its touchdown interval (waypoints N - 1 to N) [J], as
    the dynamics do it (w = v_N) and as the trapezoid rule books it (w = (v_{N-1} + v_N) / 2)."""
    B = model_of(result.config).B
    u, h = result.u[-1], result.h
    return {"dynamics": float(h * np.maximum(u * (B.T @ result.v[-1]), 0.0).sum()),
            "trapezoid": float(h * np.maximum(u * (B.T @ (result.v[-2] + result.v[-1]) / 2.0), 0.0).sum())}


def gait_figures(result: GaitResult) -> dict[str, float | bool]:
    """What the document reads from one gait: c_et as optimised and under each rule, the touchdown's energy
    (:func:`~ernie_rws.verify.touchdown_energy`) and the motors' work (:func:`~ernie_rws.verify.booked_work`) [J]."""
    out: dict[str, float | bool] = {"c_et": result.cost_of_transport, "v*": result.speed,
                                    "d_s/l": result.step_length_normalized}
    for rule, c in result.cost_of_transport_by_rule().items():
        out[f"c_et {rule}"] = c
    out.update({f"touchdown {k}": v for k, v in touchdown_energy(result).items()})
    out.update(booked_work(result))
    if result.impact is None:
        out.update({f"touchdown positive {k}": v for k, v in touchdown_positive_work(result).items()})
        out["jump at touchdown"] = touchdown_interval(result) == result.N - 1  # the interval touchdown_energy reads
    return out


def study_figures(study: TouchdownStudy, store: str | Path) -> dict[tuple[str, float, str], dict | str]:
    """(case, step, rule) -> :func:`gait_figures` of the converged gait, or its :func:`point_state` otherwise."""
    out = {}
    for case, step, form in study.points():
        state = point_state(study, Path(store), case, step, form)
        out[case, step, form.rule] = gait_figures(load_gait(Path(store) / study.file_name(case, step, form))) \
            if state == "solved" else state
    return out


def is_number(x) -> bool:
    return isinstance(x, float) and math.isfinite(x)


# -- the document ---------------------------------------------------------------------------------------------
def document_text(study: TouchdownStudy, store: str | Path) -> str:
    """The document, from ``store`` alone."""
    manifest = json.loads((Path(store) / MANIFEST).read_text(encoding="utf-8"))
    lines = [f"*Generated by `{manifest['command']}` from the gaits solved at commit {manifest['commit']} on "
             f"{manifest['date']}; do not edit: regenerate.*", ""]
    for key, figures in study_figures(study, store).items():
        lines.append(f"- {key}: {figures}")
    return "\n".join(lines) + "\n"


def write_document(study: TouchdownStudy, store: str | Path, out: str | Path) -> Path:
    """Write :func:`document_text` to ``out``."""
    text = document_text(study, store)
    return atomic_write(Path(out), lambda fh: fh.write(text))


def check_document(study: TouchdownStudy, store: str | Path, out: str | Path) -> list[str]:
    """What differs between ``out`` and what ``store`` writes (empty: nothing)."""
    return [] if Path(out).read_text(encoding="utf-8") == document_text(study, store) else [f"{out}: differs"]

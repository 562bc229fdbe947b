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
from ..transcription.hybrid import double_support
from ..transcription.seeds import pendulum_seed
from ..verify import booked_work, interval_energy, touchdown_energy
from .reporting.markdown import first_difference, markdown_table, number, percent
from .wheel_energy import touchdown_interval

TRAPEZOID, W_EQUALS_V = RATE_RULES  # eq. (14)'s rule (the paper's) and w_i = v_i
HYBRID = "hybrid"  # Formulation.rule of the hybrid transcription (no rate rule)
MANIFEST = "manifest.json"
DOCUMENT_NAME = "touchdown.md"  # the document, beside the store by default (the report links it)
CASES: dict[str, dict] = {
    "point-mass": dict(robot="point-mass", added_mass=10.0),
    "wheel-1": dict(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0),
}
STEPS = (0.6, 1.0, 1.25)  # d_s / l [-]
# where the touchdown's energy is read: the hybrid gait's rigid impact; a contact-implicit gait's last interval
# (N - 1 to N: the trailing foot pushes off, the swing foot reaches the ground unloaded at its end) and its first
# (1 to 2: by the leg swap, the landed foot is stopped there, its normal force acting from waypoint 2 on)
IMPACT, PUSH_OFF, LANDING = "rigid impact", "interval N-1 (push-off)", "interval 1 (landing)"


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

    def to_dict(self) -> dict:
        return {"cases": self.cases, "steps": list(self.steps), "N": self.N, "N_h": self.N_h}

    @classmethod
    def from_dict(cls, data: dict) -> TouchdownStudy:
        return cls(cases=dict(data["cases"]), steps=tuple(data["steps"]), N=int(data["N"]), N_h=int(data["N_h"]))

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


def write_manifest(store: str | Path, study: TouchdownStudy, command: str, commit: str, date: str) -> Path:
    """``store/manifest.json``: the study's grid, and the command, commit and date of the run that solved its gaits."""
    data = {"study": study.to_dict(), "command": command, "commit": commit, "date": date}
    text = json.dumps(data, indent=1, sort_keys=True) + "\n"
    return atomic_write(Path(store) / MANIFEST, lambda fh: fh.write(text))


def read_manifest(store: str | Path) -> tuple[TouchdownStudy, dict]:
    """The study and the manifest of ``store`` (the default study and an empty manifest where it has none yet)."""
    path = Path(store) / MANIFEST
    if not path.exists():
        return TouchdownStudy(), {}
    manifest = json.loads(path.read_text(encoding="utf-8"))
    return TouchdownStudy.from_dict(manifest["study"]), manifest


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
def interval_positive_work(result: GaitResult, i: int, B: np.ndarray) -> dict[str, float]:
    """A contact-implicit gait's motors' positive work over interval i (waypoints i - 1 to i) [J], as the dynamics do
    it (w = v_i) and as the trapezoid rule books it (w = (v_{i-1} + v_i) / 2)."""
    u, h = result.u[i], result.h
    return {"dynamics": float(h * np.maximum(u * (B.T @ result.v[i]), 0.0).sum()),
            "trapezoid": float(h * np.maximum(u * (B.T @ (result.v[i - 1] + result.v[i]) / 2.0), 0.0).sum())}


def gait_figures(result: GaitResult) -> dict:
    """What the document reads from one gait: c_et as optimised and under each rule, the touchdown's energy balance
    (the rigid impact; a contact-implicit gait's push-off and landing intervals, :data:`INTERVALS`) and the
    motors' work over the half step (:func:`~ernie_rws.verify.booked_work`) [J]."""
    out = {"c_et": result.cost_of_transport, "v*": result.speed, "d_s/l": result.step_length_normalized,
           "rules": result.cost_of_transport_by_rule(), "work": booked_work(result)}
    if result.impact is not None:
        out["touchdown"] = {IMPACT: touchdown_energy(result)}
        return out
    robot = model_of(result.config)
    index = {PUSH_OFF: result.N - 1, LANDING: 1}
    out["touchdown"] = {name: interval_energy(result, i, robot) for name, i in index.items()}
    out["push-off positive"] = interval_positive_work(result, result.N - 1, robot.B)
    out["largest jump"] = touchdown_interval(result)
    stance, swing = (result.contact_names.index(f"{foot}_z") for foot in result.foot_frames)
    out["swing loaded"] = double_support(result)  # before waypoint N
    out["swing load at N"] = float(result.lam[-1, swing])  # [N]
    out["landed load"] = float(result.lam[1, stance])  # [N] at waypoint 2: by the leg swap, the foot that landed
    return out


def study_figures(study: TouchdownStudy, store: str | Path) -> dict[tuple[str, float, str], dict | str]:
    """(case, step, rule) -> :func:`gait_figures` of the converged gait, or its :func:`point_state` otherwise."""
    out = {}
    for case, step, form in study.points():
        state = point_state(study, Path(store), case, step, form)
        out[case, step, form.rule] = gait_figures(load_gait(Path(store) / study.file_name(case, step, form))) \
            if state == "solved" else state
    return out


# -- the document ---------------------------------------------------------------------------------------------
TITLES = {f.rule: f.title for f in FORMULATIONS}


def _j(x: float | None) -> str:
    return number(x, ".2f")


def _rows(study: TouchdownStudy, figures: dict, cells: Callable[[dict], list[list[str]]], width: int) -> list[list[str]]:
    """Per point, ``cells(figures)`` (one or more rows) or its state and empty cells."""
    rows = []
    for case, step, form in study.points():
        f = figures[case, step, form.rule]
        if isinstance(f, str):
            rows.append([case, f"{step:g}", form.title, f] + [""] * (width - 4))
            continue
        rows += [[case, f"{step:g}", form.title, *r] for r in cells(f)]
    return rows


def gait_table(study: TouchdownStudy, figures: dict) -> str:
    """c_et as optimised and under each rule, v*, and where the largest velocity jump is."""
    def cells(f):
        r = f["rules"]
        jump = f.get("largest jump")
        return [["solved", number(f["v*"], ".3f"), number(f["c_et"], ".4f"), number(r.get(TRAPEZOID), ".4f"),
                 number(r.get(W_EQUALS_V), ".4f"), "-" if jump is None else str(jump)]]

    head = ["case", "d_s/l", "formulation", "state", "v*", "c_et (as optimised)", "same gait, trapezoid rule",
            "same gait, w_i = v_i", "largest velocity jump in interval"]
    return markdown_table(head, _rows(study, figures, cells, len(head)))


def touchdown_table(study: TouchdownStudy, figures: dict) -> str:
    """The kinetic energy before and after, the motors' work and the energy lost, where the touchdown is read."""
    def cells(f):
        return [[where, _j(e["before"]), _j(e["after"]), _j(e["motor_work"]), _j(e["motor_work_booked"]), _j(e["lost"])]
                for where, e in f["touchdown"].items()]

    head = ["case", "d_s/l", "formulation", "where", "kinetic energy before [J]", "after [J]",
            "motors' work, as the dynamics do it [J]", "as the trapezoid rule books it [J]",
            "lost: to the impact, or to the contacts and the integration [J]"]
    return markdown_table(head, _rows(study, figures, cells, len(head)))


def work_table(study: TouchdownStudy, figures: dict) -> str:
    """The motors' positive and net work over the half step, as the dynamics do it and as the trapezoid rule books it."""
    def cells(f):
        w = f["work"]
        trap = w.get("trapezoid_positive")
        gap = None if trap is None else 100.0 * (trap / w["dynamics_positive"] - 1.0)
        lost = sum(e["lost"] for e in f["touchdown"].values())
        return [["solved", _j(w["dynamics_positive"]), _j(trap), percent(gap), _j(w["dynamics_net"]),
                 _j(w.get("trapezoid_net")), percent(100.0 * lost / w["dynamics_net"])]]

    head = ["case", "d_s/l", "formulation", "state", "positive work, dynamics [J]", "positive work, trapezoid books [J]",
            "booked against done", "net work, dynamics [J]", "net work, trapezoid books [J]",
            "touchdown's loss of the net work"]
    return markdown_table(head, _rows(study, figures, cells, len(head)))


def _solved(figures: dict, rule: str) -> list[tuple[str, float, dict]]:
    return [(c, s, f) for (c, s, r), f in figures.items() if r == rule and not isinstance(f, str)]


def _span(values: list[float], spec: str, unit: str = "") -> str:
    lo, hi = min(values), max(values)
    return f"{lo:{spec}}{unit}" if format(lo, spec) == format(hi, spec) else f"{lo:{spec}}-{hi:{spec}}{unit}"


def _where(points: list[tuple[str, float]]) -> str:
    return ", ".join(f"{c} at d_s/l {s:g}" for c, s in points)


def state_finding(figures: dict) -> str:
    """Which gaits converged, and which did not (or were refused), by name."""
    bad = [(c, s, r, f) for (c, s, r), f in figures.items() if isinstance(f, str)]
    if not bad:
        return f"All {len(figures)} gaits converged (each solved once)."
    listed = "; ".join(f"{c} at d_s/l {s:g}, {TITLES[r]}: {f}" for c, s, r, f in bad)
    return (f"{len(figures) - len(bad)} of {len(figures)} gaits converged (each solved once); not: {listed}. Their "
            "numbers are left out.")


def booking_findings(figures: dict) -> list[str]:
    """What the trapezoid rule books against what the dynamics do: on the paper's optima, and on the w_i = v_i ones."""
    out = []
    for rule in (TRAPEZOID, W_EQUALS_V):
        pts = _solved(figures, rule)
        if not pts:
            continue
        gaps = [100.0 * (1.0 - f["work"]["trapezoid_positive"] / f["work"]["dynamics_positive"]) for _, _, f in pts]
        verb = "less" if min(gaps) > 0 else ("more" if max(gaps) < 0 else "less or more")
        c, s, f = max(pts, key=lambda p: p[1])
        w = f["work"]
        would = "books" if rule == TRAPEZOID else "would book"
        text = (f"{TITLES[rule]}: the trapezoid rule {would} {_span([abs(g) for g in gaps], '.0f', ' %')} {verb} "
                f"positive work than the dynamics do (at d_s/l {s:g}, {c}: {w['trapezoid_positive']:.1f} J against "
                f"{w['dynamics_positive']:.1f} J)")
        shares = [100.0 * (f["push-off positive"]["dynamics"] - f["push-off positive"]["trapezoid"])
                  / (f["work"]["dynamics_positive"] - f["work"]["trapezoid_positive"]) for _, _, f in pts]
        if verb == "less":
            text += f"; {_span(shares, '.0f', ' %')} of the difference is in the push-off interval alone"
        out.append(text + (" (this rule is the one its energy is optimised under)." if rule == TRAPEZOID else
                           " (its energy is optimised under w_i = v_i, the work the dynamics do)."))
    return out


def _pairs(figures: dict, a: str, b: str) -> list[tuple[str, float, dict, dict]]:
    fb = {(c, s): f for c, s, f in _solved(figures, b)}
    return [(c, s, f, fb[c, s]) for c, s, f in _solved(figures, a) if (c, s) in fb]


def contact_finding(figures: dict) -> list[str]:
    """Whether the contact-implicit gaits land as the document reads them: the swing foot unloaded up to waypoint N,
    the landed foot loaded from waypoint 2 on."""
    pts = [p for rule in (TRAPEZOID, W_EQUALS_V) for p in _solved(figures, rule)]
    if not pts:
        return []
    loaded = [(c, s) for c, s, f in pts if f["swing loaded"]]
    head = ("No contact-implicit gait loads its swing foot before waypoint N" if not loaded else
            f"The swing foot carries load before waypoint N in {_where(loaded)}")
    at_n = max(f["swing load at N"] for _, _, f in pts)
    landed = [f["landed load"] for _, _, f in pts]
    return [f"{head}; at waypoint N it carries at most {at_n:.2g} N, and at waypoint 2 the foot that landed carries "
            f"{_span(landed, '.0f', ' N')}."]


def touchdown_findings(figures: dict) -> list[str]:
    """The contact-implicit touchdown against the hybrid impact, and the energy balance of each formulation."""
    out = contact_finding(figures)
    for rule in (TRAPEZOID, W_EQUALS_V):
        pts = _solved(figures, rule)
        if not pts:
            continue
        push = [f["touchdown"][PUSH_OFF] for _, _, f in pts]
        gain = [e["after"] - e["before"] for e in push]
        text = (f"{TITLES[rule]}: in the push-off interval the motors do {_span([e['motor_work'] for e in push], '.1f', ' J')} "
                f"of work, of which the trapezoid rule books {_span([e['motor_work_booked'] for e in push], '.1f', ' J')}, "
                f"and the kinetic energy {'rises' if min(gain) > 0 else 'changes'} by {_span(gain, '.1f', ' J')}; in the "
                f"landing interval after it the contacts and the integration take "
                f"{_span([f['touchdown'][LANDING]['lost'] for _, _, f in pts], '.1f', ' J')}")
        pairs = _pairs(figures, rule, HYBRID)
        if pairs:
            ratio = [f["touchdown"][LANDING]["lost"] / h["touchdown"][IMPACT]["lost"] for _, _, f, h in pairs]
            text += (f", {_span(ratio, '.1f')} times what the hybrid gait's rigid impact loses at the same case and "
                     "step length (no motor works in a rigid impact)")
        out.append(text + ".")
    out += balance_findings(figures)
    return out


def balance_findings(figures: dict) -> list[str]:
    """Over a periodic half step the motors' net work is the energy the contacts, the impact and the integration
    take: how much of it the touchdown takes, per formulation."""
    out = []
    hyb = _solved(figures, HYBRID)
    if hyb:
        gap = [abs(f["work"]["dynamics_net"] - f["touchdown"][IMPACT]["lost"]) for _, _, f in hyb]
        rel = [100.0 * g / f["work"]["dynamics_positive"] for g, (_, _, f) in zip(gap, hyb)]
        worst = _where([(c, s) for (c, s, _), g in zip(hyb, gap) if g == max(gap)])
        out.append(f"{TITLES[HYBRID]}: the motors' net work over the phase equals the rigid impact's loss to within "
                   f"{_span(gap, '.2f', ' J')} ({_span(rel, '.1f', ' %')} of their positive work; the largest at "
                   f"{worst}), as it must over a periodic phase with the stance foot pinned.")
    for rule in (TRAPEZOID, W_EQUALS_V):
        pts = _solved(figures, rule)
        if pts:
            net = [f["work"]["dynamics_net"] for _, _, f in pts]
            share = [100.0 * sum(e["lost"] for e in f["touchdown"].values()) / f["work"]["dynamics_net"] for _, _, f in pts]
            out.append(f"{TITLES[rule]}: the motors' net work over the half step, as the dynamics do it, is "
                       f"{_span(net, '.1f', ' J')}; the push-off and landing intervals take {_span(share, '.0f', ' %')} "
                       "of it, the other intervals (the contacts and backward Euler's damping) the rest.")
    return out


def cost_findings(figures: dict) -> list[str]:
    """c_et: the hybrid optimum against each contact-implicit one, and the paper's optima under the other rule."""
    out = []
    for rule in (TRAPEZOID, W_EQUALS_V):
        pairs = _pairs(figures, HYBRID, rule)
        if pairs:
            ratio = [h["c_et"] / f["c_et"] for _, _, h, f in pairs]
            by_step = "; ".join(f"{c} at d_s/l {s:g}: {h['c_et'] / f['c_et']:.2f}" for c, s, h, f in pairs)
            out.append(f"The hybrid optimum's c_et is {_span(ratio, '.2f')} times that of the {TITLES[rule]} optimum "
                       f"({by_step}).")
    pts = _solved(figures, TRAPEZOID)
    if pts:
        ratio = [f["rules"][W_EQUALS_V] / f["rules"][TRAPEZOID] for _, _, f in pts]
        c, s, f = pts[ratio.index(max(ratio))]
        out.append(f"Booked under w_i = v_i, the {TITLES[TRAPEZOID]} optima cost {_span(ratio, '.2f')} times their "
                   f"trapezoid c_et, the most at d_s/l {s:g} ({c}: {f['rules'][W_EQUALS_V]:.4f} against "
                   f"{f['rules'][TRAPEZOID]:.4f}).")
    return out


INTRO = ("Per formulation, robot and step length: where the energy goes at touchdown, and the motors' work each rate "
         "rule books against the work the dynamics do (issue 37, item 5), from numeric Pinocchio and the gait files "
         "alone (`ernie_rws.verify.touchdown`). A hybrid gait's touchdown is a rigid, perfectly plastic impact: it "
         "loses 1/2 (v- - v+)' M (v- - v+), and no motor acts in it. A contact-implicit gait has no impact: the "
         "swing foot reaches the ground, unloaded, at the end of the last backward-Euler interval (N-1, in which the "
         "trailing foot pushes off), and is stopped in the first (1, by the leg swap; its normal force acts from "
         "waypoint 2 on). For each of these intervals: the kinetic energy before and after it, the motors' work "
         "as the dynamics do it (u_i B' v_i h, since q_i - q_{i-1} = h v_i) and as the trapezoid rule books it, and "
         "what the contacts and the integration took (the mechanical energy's drop plus the motors' work). Over the "
         "half step, the positive work is what eq. (12) books beyond the copper losses (eta_pos 1, the limbs "
         "without regeneration); under w_i = v_i it is the work the dynamics do.")


def header(manifest: dict) -> str:
    """The document's first line: the command, the commit and the date the store's gaits were solved at."""
    return (f"*Generated by `{manifest.get('command', '?')}` from the gaits its run at commit "
            f"{manifest.get('commit', '?')} on {manifest.get('date', '?')} left in the store (its {MANIFEST}; a gait "
            "taken with --reuse was solved before, from the same seed); do not edit: regenerate (`--check` compares).*")


def document_text(store: str | Path) -> str:
    """The document, from ``store``'s gait files and manifest (the study's grid, the run) alone."""
    study, manifest = read_manifest(store)
    figures = study_figures(study, store)
    grid = (f"Contact-implicit gaits on N = {study.N} waypoints, each from the built-in seed; hybrid gaits on "
            f"N_h = {study.N_h} Hermite-Simpson intervals, refined from the trapezoid optimum of the same case and step "
            f"length (`refine_gait`). Cases: " + "; ".join(f"{c} ({', '.join(f'{k} {v}' for k, v in kw.items())})"
                                                           for c, kw in study.cases.items()) + ".")
    lines = [header(manifest), "", "# Why the contact-implicit long steps look cheap: the touchdown's energy and the "
             "work each rate rule books", "", INTRO, "", grid, "", "## Findings", ""]
    lines += [f"- {s}" for s in [state_finding(figures), *booking_findings(figures), *touchdown_findings(figures),
                                 *cost_findings(figures)]]
    lines += ["", "## c_et", "", gait_table(study, figures), "", "## The touchdown", "", touchdown_table(study, figures),
              "", "## The motors' work over the half step", "", "Booked against done: the trapezoid rule's positive "
              "work relative to the dynamics'. The touchdown's loss: the impact's, or the push-off and landing "
              "intervals' together, as a share of the net work the dynamics do.", "", work_table(study, figures)]
    return "\n".join(lines) + "\n"


def write_document(store: str | Path, out: str | Path) -> Path:
    """Write :func:`document_text` to ``out``."""
    text = document_text(store)
    return atomic_write(Path(out), lambda fh: fh.write(text))


def check_document(store: str | Path, out: str | Path) -> list[str]:
    """What differs between the document at ``out`` and what ``store`` writes: one line naming the file and its first
    differing line (empty: nothing differs)."""
    text = document_text(store)
    try:
        old = Path(out).read_text(encoding="utf-8")
    except FileNotFoundError:
        return [f"{out}: missing ({store} writes it)"]
    found = first_difference(old, text)
    if found is None:
        return []
    line, got, want = found
    return [f"{out}:{line}: differs from what {store} writes\n  committed: {got}\n  generated: {want}"]

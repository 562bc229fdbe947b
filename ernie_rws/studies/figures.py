"""Figs. 4-8 of the paper, drawn from any results store.

A study's points are read from the store (:func:`study_points`): each is *solved* (a converged
gait, its c_et plotted), *infeasible* (stored with success False: marked with an ``x`` on the
bottom of the axes, never plotted as a cost) or *missing* (not in the store: left out). A
reduction of c_et, ``100 (c_baseline - c_case) / c_baseline`` [%] at the same axis value, is
plotted only where both sides converged (:func:`study_reductions`).

Figures are :class:`matplotlib.figure.Figure` objects drawn without pyplot (Agg backend), each
written as PNG and SVG by :func:`draw_figures`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..config import ProblemConfig
from ..result import GaitResult
from .paper import FIG6_SPEED
from .store import ResultStore
from .sweep import Case, Study

SOLVED, INFEASIBLE, MISSING = "solved", "infeasible", "missing"
FORMATS = ("png", "svg")
DPI = 120
SIZE = (7.0, 4.5)  # [in] one panel
INFEASIBLE_Y = 0.03  # [axes fraction] where infeasible points are marked
AXIS_LABELS = {
    "speed": "normalized speed v / sqrt(g l) [-]",
    "step-length": "normalized step length d_s / l [-]",
    "mass-ratio": "body-to-leg mass ratio [-]",
    "wheel-mass": "added mass [kg]",
}
COST_LABEL = "specific cost of transport c_et [-]"
REDUCTION_LABEL = "c_et reduction vs baseline [%]"


# ----------------------------------------------------------------------------- reading a study


@dataclass(frozen=True)
class Point:
    """One point of a study as the store holds it.

    state: ``"solved"``, ``"infeasible"`` or ``"missing"``; cost, speed, step_length: c_et [-],
    v* [-] and d_s / l [-] of a solved point (None otherwise); status: the solver's status;
    seed: the label of the attempt whose result was kept; attempts: the number of tries.
    """

    case: str
    value: float
    config: ProblemConfig
    state: str
    cost: float | None = None
    speed: float | None = None
    step_length: float | None = None
    status: str | None = None
    seed: str | None = None
    attempts: int = 0

    @property
    def solved(self) -> bool:
        return self.state == SOLVED


def kept_seed(record: dict) -> str | None:
    """The seed label of the attempt whose result a solved record keeps (its cost matches best)."""
    cost = record.get("figures", {}).get("cost_of_transport")
    tries = [a for a in record.get("attempts", []) if a.get("success") and a.get("cost_of_transport") is not None]
    if not record.get("success") or not tries:
        return record.get("figures", {}).get("seed") if record.get("success") else None
    if cost is None or not math.isfinite(cost):
        return tries[-1].get("seed")
    return min(tries, key=lambda a: abs(a["cost_of_transport"] - cost)).get("seed")


def read_point(store: ResultStore, case: Case, value: float, config: ProblemConfig) -> Point:
    """The stored state of one configuration (a record, or a gait file whose record is not written)."""
    record = store.record(config)
    if record is None:
        if not store.has(config):
            return Point(case.label, value, config, MISSING)
        result = store.get(config, infeasible=True)  # gait written, record not yet
        if result is None or not result.success:
            return Point(case.label, value, config, INFEASIBLE, status=None if result is None else result.status, attempts=1)
        return Point(case.label, value, config, SOLVED, float(result.cost_of_transport), float(result.speed),
                     float(result.step_length_normalized), result.status, result.seed, 1)
    attempts = len(record.get("attempts", []))
    if not record["success"]:
        return Point(case.label, value, config, INFEASIBLE, status=record["status"], attempts=attempts)
    fig = record["figures"]
    return Point(case.label, value, config, SOLVED, float(fig["cost_of_transport"]), float(fig["speed"]),
                 float(fig["step_length"]), record["status"], kept_seed(record), attempts)


def study_points(store: ResultStore, study: Study) -> dict[str, list[Point]]:
    """Every point of ``study``, by case label, in the order of the axis values."""
    return {case.label: [read_point(store, case, v, study.config(case, v)) for v in study.values] for case in study.cases}


def reduction_percent(cost: float, baseline: float) -> float:
    """c_et reduction of ``cost`` relative to ``baseline`` [%]: 100 (c_baseline - c) / c_baseline."""
    return 100.0 * (baseline - cost) / baseline


@dataclass(frozen=True)
class Reduction:
    """The c_et reduction of a case against its baseline at one axis value.

    state: ``"solved"`` (both converged: ``percent`` holds the reduction), ``"infeasible"``
    (either side stored as infeasible) or ``"missing"`` (either side not in the store).
    """

    case: str
    value: float
    state: str
    percent: float | None
    point: Point
    baseline: Point


def pair_reduction(point: Point, baseline: Point) -> Reduction:
    if point.solved and baseline.solved:
        return Reduction(point.case, point.value, SOLVED, reduction_percent(point.cost, baseline.cost), point, baseline)
    state = INFEASIBLE if INFEASIBLE in (point.state, baseline.state) else MISSING
    return Reduction(point.case, point.value, state, None, point, baseline)


def study_reductions(store: ResultStore, study: Study, points: dict[str, list[Point]] | None = None
                     ) -> dict[str, list[Reduction]]:
    """The reduction of every case that names a ``baseline``, by case label, along the axis."""
    points = study_points(store, study) if points is None else points
    out = {}
    for case in study.cases:
        if case.baseline is None:
            continue
        out[case.label] = [pair_reduction(p, b) for p, b in zip(points[case.label], points[case.baseline])]
    return out


def wheel_case(study: Study, regen: float = 1.0, mass: float = 10.0) -> Case | None:
    """The case of a study whose robot is a wheel of ``mass`` [kg] with eta_neg ``regen``, if any."""
    for case in study.cases:
        cfg = case.config
        if cfg.has_wheel and math.isclose(cfg.eta_neg_wheel, regen) and math.isclose(cfg.added_mass, mass):
            return case
    return None


# ----------------------------------------------------------------------------- drawing


def _new_axes(rows: int = 1, size: tuple[float, float] = SIZE, sharex: bool = True) -> list[Axes]:
    fig = Figure(figsize=(size[0], size[1] * rows), dpi=DPI, layout="constrained")
    return list(np.atleast_1d(fig.subplots(rows, 1, sharex=sharex)))


def _mark_infeasible(ax: Axes, xs: list[float], color, case: str) -> None:
    """An ``x`` at the bottom of the axes for each infeasible axis value (no cost is drawn)."""
    if xs:
        ax.plot(xs, [INFEASIBLE_Y] * len(xs), ls="none", marker="x", ms=8, mew=2, color=color, clip_on=False,
                transform=ax.get_xaxis_transform(), gid=f"infeasible:{case}")


def _finish(ax: Axes, xlabel: str | None, ylabel: str, any_infeasible: bool, title: str = "") -> None:
    handles, labels = ax.get_legend_handles_labels()
    if any_infeasible:
        handles.append(Line2D([], [], ls="none", marker="x", ms=8, mew=2, color="0.3"))
        labels.append("infeasible (no converged gait)")
    if handles:
        ax.legend(handles, labels, loc="best", fontsize="small")
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)


def plot_costs(ax: Axes, points: dict[str, list[Point]], labels: list[str] | None = None) -> bool:
    """c_et over the axis value for each case (a gap where a point is not solved); returns whether
    any point was marked infeasible."""
    marked = False
    for k, label in enumerate(labels or list(points)):
        pts, color = points[label], f"C{k}"
        xs = [p.value for p in pts if p.state != MISSING]
        ys = [p.cost if p.solved else math.nan for p in pts if p.state != MISSING]
        if any(math.isfinite(y) for y in ys):
            ax.plot(xs, ys, marker="o", ms=4, color=color, label=label, gid=f"cost:{label}")
        bad = [p.value for p in pts if p.state == INFEASIBLE]
        _mark_infeasible(ax, bad, color, label)
        marked |= bool(bad)
    return marked


def plot_reductions(ax: Axes, reductions: dict[str, list[Reduction]], colors: dict[str, str] | None = None) -> bool:
    """% reduction over the axis value for each case (only where both sides converged); an ``x``
    where either side is infeasible. ``colors``: by case label (default C0, C1, ...). Returns
    whether any was marked."""
    marked = False
    for k, (label, reds) in enumerate(reductions.items()):
        color = (colors or {}).get(label, f"C{k}")
        xs = [r.value for r in reds if r.state != MISSING]
        ys = [r.percent if r.state == SOLVED else math.nan for r in reds if r.state != MISSING]
        if any(math.isfinite(y) for y in ys):
            ax.plot(xs, ys, marker="o", ms=4, color=color, label=label, gid=f"reduction:{label}")
        bad = [r.value for r in reds if r.state == INFEASIBLE]
        _mark_infeasible(ax, bad, color, label)
        marked |= bool(bad)
    ax.axhline(0.0, color="k", lw=0.6)
    return marked


def fig4(store: ResultStore, study: Study) -> Figure:
    """Fig. 4: c_et at the optimal speed and step length over the body-to-leg mass ratio."""
    (ax,) = _new_axes()
    marked = plot_costs(ax, study_points(store, study))
    _finish(ax, AXIS_LABELS[study.axis], COST_LABEL, marked, study.title)
    return ax.figure


def case_colors(study: Study) -> dict[str, str]:
    """A colour per case, by its position in the study: the same in every panel."""
    return {case.label: f"C{k}" for k, case in enumerate(study.cases)}


def _reduction_figure(store: ResultStore, study: Study) -> Figure:
    (ax,) = _new_axes()
    marked = plot_reductions(ax, study_reductions(store, study), case_colors(study))
    _finish(ax, AXIS_LABELS[study.axis], REDUCTION_LABEL, marked, study.title)
    return ax.figure


def fig5(store: ResultStore, study: Study) -> Figure:
    """Fig. 5: % reduction of c_et by each wheel against its point-mass baseline, over speed."""
    return _reduction_figure(store, study)


def fig6_result(store: ResultStore, study: Study, speed: float = FIG6_SPEED) -> GaitResult | None:
    """The Fig. 6 gait: the fig5 study's 10 kg, 100 % regenerative wheel at v* = ``speed``, if solved."""
    case = wheel_case(study, 1.0, 10.0)
    if case is None:
        return None
    value = min(study.values, key=lambda v: abs(v - speed))
    if not math.isclose(value, speed, abs_tol=1e-9):
        return None
    return store.get(study.config(case, value))


def fig6(store: ResultStore, study: Study) -> Figure | None:
    """Fig. 6: positions, velocities and torques of the 10 kg, eta_neg 1 wheel gait at v* = 0.18."""
    result = fig6_result(store, study)
    if result is None:
        return None
    from ..plots import plot_gait

    return plot_gait(result)


def fig7(store: ResultStore, study: Study) -> Figure:
    """Fig. 7: c_et over normalized step length (top) and each wheel's % reduction (bottom)."""
    top, bottom = _new_axes(2, (SIZE[0], 0.8 * SIZE[1]))
    points = study_points(store, study)
    marked = plot_costs(top, points)
    _finish(top, None, COST_LABEL, marked, study.title)
    top.tick_params(labelbottom=True)
    marked = plot_reductions(bottom, study_reductions(store, study, points), case_colors(study))
    _finish(bottom, AXIS_LABELS[study.axis], REDUCTION_LABEL, marked)
    return top.figure


def fig8(store: ResultStore, study: Study) -> Figure:
    """Fig. 8: % reduction of c_et by wheels of several masses against equal point masses, over speed."""
    return _reduction_figure(store, study)


# figure name -> (study name, drawing function)
FIGURES = {
    "fig4": ("fig4", fig4),
    "fig5": ("fig5", fig5),
    "fig6": ("fig5", fig6),
    "fig7": ("fig7", fig7),
    "fig8": ("fig8", fig8),
}


def figure_paths(out_dir: str | Path, name: str) -> list[Path]:
    return [Path(out_dir) / f"{name}.{fmt}" for fmt in FORMATS]


def draw_figures(store: ResultStore | str | Path, out_dir: str | Path, studies: list[Study]) -> list[Path]:
    """Draw Figs. 4-8 of whichever of ``studies`` are given (by name: fig4, fig5, fig7, fig8; Fig. 6
    from fig5) into ``out_dir`` as PNG and SVG; returns the paths written.

    A figure is drawn when its study has at least one point in the store (Fig. 6: when its gait
    converged); points missing from the store are left out.
    """
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    by_name = {s.name: s for s in studies}
    written = []
    for name, (study_name, draw) in FIGURES.items():
        study = by_name.get(study_name)
        if study is None:
            continue
        if all(p.state == MISSING for pts in study_points(store, study).values() for p in pts):
            continue
        fig = draw(store, study)
        if fig is None:
            continue
        for path in figure_paths(out_dir, name):
            fig.savefig(path, dpi=DPI)
            written.append(path)
    return written

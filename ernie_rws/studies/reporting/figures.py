"""The studies' figures, drawn from any results store: Figs. 4-8 of the paper and the further studies'.

Points are read by :mod:`~ernie_rws.studies.storage.readback`: a *solved* point's c_et is plotted, an
*infeasible* one is marked with an ``x`` on the bottom of the axes (never plotted as a cost), a
*missing* one is left out; a reduction is plotted only where both sides converged. Beyond the paper:
the grid convergence (:func:`plot_convergence`), the feasibility limit (:func:`plot_limits`), the
local optima of the searches (:func:`plot_search_histograms`) and the wheel's torque profiles
(:func:`plot_wheel_strategies`).

Figures are :class:`matplotlib.figure.Figure` objects drawn without pyplot (Agg backend), each
written as PNG and SVG by :func:`draw_figures` (Figs. 4-8).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ...config import RATE_RULES
from ...plots import new_figure, plot_gait
from ..convergence import CASES as CONVERGENCE_CASES
from ..convergence import GRIDS, ROBOTS, convergence_rows
from ..headline import by_case
from ..limits import FIG7_END, FeasibilityLimit
from ..optima import search_summary
from ..storage.readback import INFEASIBLE, MISSING, SOLVED, Point, Reduction, fig6_result, study_points, study_reductions
from ..storage.store import ResultStore
from ..strategy import KICK_WINDOW, STRATEGY_CASES, wheel_strategies, wheel_torque
from ..study import AXES, Study

FORMATS = ("png", "svg")
DPI = 120
SIZE = (7.0, 4.5)  # [in] one panel
INFEASIBLE_Y = 0.03  # [axes fraction] where infeasible points are marked
COST_LABEL = "specific cost of transport c_et [-]"
REDUCTION_LABEL = "c_et reduction vs baseline [%]"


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
    _finish(ax, AXES[study.axis].label, COST_LABEL, marked, study.title)
    return ax.figure


def case_colors(study: Study) -> dict[str, str]:
    """A colour per case, by its position in the study: the same in every panel."""
    return {case.label: f"C{k}" for k, case in enumerate(study.cases)}


def _reduction_figure(store: ResultStore, study: Study) -> Figure:
    (ax,) = _new_axes()
    marked = plot_reductions(ax, study_reductions(store, study), case_colors(study))
    _finish(ax, AXES[study.axis].label, REDUCTION_LABEL, marked, study.title)
    return ax.figure


def fig5(store: ResultStore, study: Study) -> Figure:
    """Fig. 5: % reduction of c_et by each wheel against its point-mass baseline, over speed."""
    return _reduction_figure(store, study)


def fig6(store: ResultStore, study: Study) -> Figure | None:
    """Fig. 6: positions, velocities and torques of the 10 kg, eta_neg 1 wheel gait at v* = 0.18."""
    result = fig6_result(store, study)
    if result is None:
        return None
    return plot_gait(result)


def fig7(store: ResultStore, study: Study) -> Figure:
    """Fig. 7: c_et over normalized step length (top) and each wheel's % reduction (bottom)."""
    top, bottom = _new_axes(2, (SIZE[0], 0.8 * SIZE[1]))
    points = study_points(store, study)
    marked = plot_costs(top, points)
    _finish(top, None, COST_LABEL, marked, study.title)
    top.tick_params(labelbottom=True)
    marked = plot_reductions(bottom, study_reductions(store, study, points), case_colors(study))
    _finish(bottom, AXES[study.axis].label, REDUCTION_LABEL, marked)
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
    """The PNG and SVG paths of figure ``name`` in ``out_dir``."""
    return [Path(out_dir) / f"{name}.{fmt}" for fmt in FORMATS]


def draw_figures(store: ResultStore | str | Path, out_dir: str | Path, studies: list[Study]) -> list[Path]:
    """Draw Figs. 4-8 of whichever of ``studies`` are given (by name: fig4, fig5, fig7, fig8; Fig. 6
    from fig5) into ``out_dir`` as PNG and SVG; returns the paths written.

    A figure is drawn when its study has at least one point in the store (Fig. 6: when its gait
    converged); points missing from the store are left out.
    """
    store = ResultStore(store) if isinstance(store, (str, Path)) else store  # or a store-like reader (a dataset's)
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
            # no date, a fixed id salt: the same data and matplotlib give the same bytes
            with matplotlib.rc_context({"svg.hashsalt": "ernie-rws"}):
                fig.savefig(path, dpi=DPI, metadata={"Date": None} if path.suffix == ".svg" else None)
            written.append(path)
    return written


def plot_convergence(store: ResultStore, grids=GRIDS, rules=RATE_RULES) -> Figure:
    """c_et against N (log axis), one panel per case: both robots, optimised under each rule."""
    rows = convergence_rows(store, grids, rules)
    fig = new_figure((10, 4))
    axes = fig.subplots(1, len(CONVERGENCE_CASES), squeeze=False)[0]
    for ax, case in zip(axes, CONVERGENCE_CASES, strict=True):
        for k, (robot, rule) in enumerate((r, u) for r in ROBOTS for u in rules):
            pts = [(r.N, r.cost[robot, rule]) for r in rows if r.case == case and r.rule == rule and r.cost[robot, rule]]
            if pts:
                xs, ys = zip(*pts, strict=True)
                ax.plot(xs, ys, marker="o", ls="-" if rule == "trapezoid" else "--", color=f"C{k // len(rules)}",
                        label=f"{robot}, {rule}", gid=f"convergence:{case}:{robot}:{rule}")
        ax.set_xscale("log")
        ax.minorticks_off()  # the log axis's minor labels (4 x 10^1, ...) would overprint the grids'
        ax.set_xticks(list(grids), [str(n) for n in grids])
        ax.set_xlabel("waypoints N")
        ax.set_ylabel("c_et")
        ax.set_title(case)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small")
    return fig


def plot_limits(limits: list[FeasibilityLimit]) -> Figure:
    """Fig. 7 extended: c_et of every feasible trial optimum over d_s / l per case, the first
    infeasible step marked x on the axis; Fig. 7's range ends at the dotted line."""
    fig = new_figure((6.0, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    for lim in limits:
        ok = sorted((t.step, t.cost_of_transport) for t in lim.trials if t.feasible and t.cost_of_transport is not None)
        line, = ax.plot([s for s, _ in ok], [c for _, c in ok], "o-", label=lim.label)
        if lim.first_infeasible is not None:
            ax.plot([lim.first_infeasible], [0.0], "x", color=line.get_color(), clip_on=False)
    ax.axvline(FIG7_END, color="0.5", ls=":", lw=1)
    ax.set_xlabel("normalized step length d_s / l [-]")
    ax.set_ylabel("c_et [-]")
    ax.set_ylim(bottom=0.0)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    return fig


def _panels(n: int, size: tuple[float, float] = (4.2, 3.0)):
    cols = min(n, 2)
    rows = max(1, math.ceil(n / cols))
    fig = new_figure((size[0] * cols, size[1] * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes


def plot_search_histograms(store: ResultStore | str | Path, quick: bool = False) -> Figure:
    """One panel per case: histograms of the distinct local optima's c_et of the point mass and of
    the eta_neg = 1 wheel (each optimum counted once; the best marked by a vertical line)."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    cases = by_case(quick)
    fig, axes = _panels(len(cases))
    for ax, (case, items) in zip(axes, cases.items()):
        shown = [i for i in items if not i.config.has_wheel or i.config.eta_neg_wheel == 1.0]  # point mass, eta_neg 1
        summaries = {i.label: search_summary(store, i.config) for i in shown}
        costs = {label: [o.cost for o in s.optima] for label, s in summaries.items()}
        every = [c for cs in costs.values() for c in cs]
        if every:
            lo, hi = min(every), max(every)
            bins = np.linspace(lo, hi if hi > lo else lo * 1.001 + 1e-9, 16)
            for (label, cs), color in zip(costs.items(), ("C0", "C3")):
                if cs:
                    ax.hist(cs, bins=bins, alpha=0.55, color=color, label=f"{label} ({len(cs)} optima)")
                    ax.axvline(min(cs), color=color, lw=1.0, ls="--")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no converged result", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("c_et of a local optimum [-]")
        ax.set_ylabel("local optima")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    return fig


def plot_wheel_strategies(store: ResultStore | str | Path, quick: bool = False,
                          cases: Sequence[str] = STRATEGY_CASES) -> Figure:
    """The wheel torque over the step (normalised time) of the best optimum and of the best optimum
    of the kick shape, if any, of the eta_neg = 1 wheel: one panel per case."""
    found = wheel_strategies(store, quick, cases)
    fig, axes = _panels(max(len(found), 1))
    for ax, sc in zip(axes, found):
        for result, index, style, what in ((sc.best, sc.best_index, "-", "best"), (sc.kick, sc.kick_index, "--", "best kick")):
            if result is None or (what == "best kick" and index == sc.best_index):
                continue
            s, u_w = wheel_torque(result)
            ax.plot(s, u_w, style, label=f"{what} (seed {index}), c_et {result.cost_of_transport:.5f}")
        ax.axvspan(KICK_WINDOW, 1.0, color="0.9", zorder=0)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_title(f"{sc.case}: {sc.best_strategy or 'no converged result'}" +
                     ("" if sc.kick is not None else "; no kick-shaped optimum"), fontsize=9)
        ax.set_xlabel("normalised time t / T [-]")
        ax.set_ylabel("wheel torque u_w [N m]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    return fig

"""The headline configurations searched (issue 10, items 5 and 8): the plan, its report section,
the histogram of local optima, and the paper's wheel strategy ("kick before touchdown").

The plan: the 10 kg point mass and the 10 kg wheel at eta_neg 0, 0.5 and 1, each at the optimal
gait (speed and step free), at v* 0.18, and at d_s/l 1.0 and 1.25 (speed free), searched with
:data:`~ernie_rws.studies.search.SEARCH_SEEDS` seeds; the quick mode (CI) runs N = 30, a few
seeds, and only the optimal gait and v* 0.18.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..config import ProblemConfig
from ..result import GaitResult
from .figures import reduction_percent
from .paper import FIG6_SPEED, QUICK_N, REGENS, point_mass, wheel
from .report import markdown_table
from .search import (
    COST_TOLERANCE,
    SEARCH_SEEDS,
    TRAJECTORY_TOLERANCE,
    SearchRun,
    SearchSummary,
    run_search,
    search_results,
    search_summary,
)
from .store import ResultStore

QUICK_SEEDS = 4  # seeds per configuration in quick mode
# the cases of the search: label -> the fields that fix the gait (None: free)
CASES = (
    ("optimal", {"speed": None, "step_length": None}),
    (f"v* {FIG6_SPEED}", {"speed": FIG6_SPEED, "step_length": None}),
    ("d_s/l 1.0", {"speed": None, "step_length": 1.0}),
    ("d_s/l 1.25", {"speed": None, "step_length": 1.25}),
)
QUICK_CASES = 2  # quick mode: the first two cases only
BASELINE = "10 kg point mass"


def _wheel_label(regen: float) -> str:
    return f"10 kg RWS, {int(100 * regen)} % regeneration"


@dataclass(frozen=True)
class SearchCase:
    """One searched configuration: its case (gait), its variant label, the configuration, its seeds."""

    case: str
    label: str
    config: ProblemConfig
    seeds: int


def headline_search_configs(quick: bool = False) -> list[SearchCase]:
    """The searched configurations, case by case, the point mass first and the wheels by rising eta_neg.

    That order matters: :func:`run_headline_search` seeds each variant from the best optima of the
    variants before it in the same case.
    """
    kw = {"N": QUICK_N} if quick else {}
    seeds = QUICK_SEEDS if quick else SEARCH_SEEDS
    out = []
    for case, fixed in CASES[:QUICK_CASES] if quick else CASES:
        out.append(SearchCase(case, BASELINE, point_mass(10.0, **fixed, **kw), seeds))
        out += [SearchCase(case, _wheel_label(r), wheel(10.0, r, **fixed, **kw), seeds) for r in REGENS]
    return out


def best_search_result(store: ResultStore, config: ProblemConfig) -> GaitResult | None:
    """The cheapest converged result of a configuration's stored search, or None."""
    summary = search_summary(store, config)
    return None if summary.best_index is None else store.search_result(config, summary.best_index)


def run_headline_search(store: ResultStore | str | Path, quick: bool = False, workers: int | None = None,
                        scheduler: str | None = None, progress: bool = True, solve=None, executor=None,
                        seeds: int | None = None) -> list[SearchRun]:
    """Search every headline configuration into ``store``; re-running resumes.

    Within a case each variant is also seeded (after the built-in seed) from the best optimum found
    for each variant before it (the point mass's with the wheel idling, lower regenerations' as they
    are), so that the orderings physics guarantees (a wheel no dearer than the point mass, no dearer
    at more regeneration) can hold for the searches' best results. ``solve`` and ``executor`` as in
    :func:`~ernie_rws.studies.search.run_search`; ``seeds``: seeds per configuration instead of the
    plan's (the first K seeds of a search do not depend on K, so a later run with more resumes it).
    """
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    runs, done = [], {}
    for item in headline_search_configs(quick):
        others = [r for r in (best_search_result(store, c) for c in done.get(item.case, [])) if r is not None]
        runs.append(run_search(item.config, seeds or item.seeds, store, others=others, workers=workers, scheduler=scheduler,
                               executor=executor, progress=progress, solve=solve))
        done.setdefault(item.case, []).append(item.config)
    return runs


def _by_case(quick: bool) -> dict[str, list[SearchCase]]:
    cases: dict[str, list[SearchCase]] = {}
    for item in headline_search_configs(quick):
        cases.setdefault(item.case, []).append(item)
    return cases


def _fmt(x: float, spec: str = ".5f") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


def _pct(cost: float, baseline: float) -> str:
    if not (math.isfinite(cost) and math.isfinite(baseline)):
        return "-"
    return f"{reduction_percent(cost, baseline):.1f} %"


def search_section(store: ResultStore | str | Path, quick: bool = False) -> str:
    """Markdown for the report: per case a table of the point mass and each wheel (best c_et,
    distinct optima, converged/total, median local optimum) and the wheel's reduction three ways."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    lines = ["Each configuration is solved from K seeds (the built-in seed, the best optima of the variants "
             "before it in the table, perturbed pendulum seeds and random wheel kicks; `ernie-rws search`). "
             f"Results within {100 * COST_TOLERANCE:g} % in c_et and {TRAJECTORY_TOLERANCE:g} rad RMS in the joint paths "
             "count as one local optimum. "
             "Reductions against the point mass, three ways: best wheel against best point mass (the claim), "
             "best wheel against the point mass's median local optimum, and median against median.", ""]
    for case, items in _by_case(quick).items():
        summaries = {item.label: search_summary(store, item.config) for item in items}
        base = summaries[BASELINE]
        rows = []
        for item in items:
            s = summaries[item.label]
            row = [item.label, _fmt(s.best_cost), str(s.n_optima), f"{s.n_converged}/{s.n_seeds} of {item.seeds}",
                   _fmt(s.median_optimum_cost)]
            if item.label == BASELINE:
                row += ["", "", ""]
            else:
                row += [_pct(s.best_cost, base.best_cost), _pct(s.best_cost, base.median_optimum_cost),
                        _pct(s.median_optimum_cost, base.median_optimum_cost)]
            rows.append(row)
        lines += [f"### {case}", "", markdown_table(
            ["variant", "best c_et", "distinct optima", "converged/stored", "median optimum c_et",
             "reduction best/best", "best/median", "median/median"], rows), ""]
    return "\n".join(lines)


def _panels(n: int, size: tuple[float, float] = (4.2, 3.0)):
    from ..plots import new_figure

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
    cases = _by_case(quick)
    fig, axes = _panels(len(cases))
    shown = (BASELINE, _wheel_label(1.0))
    for ax, (case, items) in zip(axes, cases.items()):
        summaries = {i.label: search_summary(store, i.config) for i in items if i.label in shown}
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


# ----------------------------------------------------------------------------- the wheel's strategy

KICK_WINDOW = 0.8  # [-] the kick must peak after this fraction of the step (its last 20 %)
KICK_FRACTION = 0.5  # [-] ... above this fraction of the profile's max |u_w|
IDLE_TORQUE = 1e-3  # [-] of the wheel's torque limit: below it everywhere, the wheel idles
KICK, REVERSED, IDLE, OTHER = "kick before touchdown", "reversed kick before touchdown", "idle", "other"


def wheel_torque(result: GaitResult) -> tuple[np.ndarray, np.ndarray]:
    """Normalised time s = t / T [-] and the wheel motor's torque u_w [N m] of a wheel gait."""
    s = (result.t - result.t[0]) / (result.t[-1] - result.t[0])
    return s, result.u[:, result.actuator_names.index("wheel")]


def wheel_strategy(result: GaitResult) -> str:
    """The shape of a wheel gait's torque profile: :data:`KICK`, :data:`REVERSED`, :data:`IDLE` or :data:`OTHER`.

    The rule (the paper's "strong positive wheel torque shortly before touchdown"): the largest
    positive u_w in the last 20 % of the step (s >= :data:`KICK_WINDOW`, touchdown at s = 1) is at
    least :data:`KICK_FRACTION` of the profile's max |u_w| over the whole step. The same with the
    sign flipped (the largest negative u_w there) is a reversed kick: the paper's sign convention
    for the wheel torque is not stated, ours is the joint's (torque on the wheel about +y, reacting
    on the torso). Both at once (a positive and a negative peak late in the step) count as a kick.
    A profile below :data:`IDLE_TORQUE` of the torque limit everywhere is ``"idle"`` (the point-mass gait).
    """
    s, u_w = wheel_torque(result)
    peak = float(np.max(np.abs(u_w)))
    if peak < IDLE_TORQUE * result.config.wheel_torque_max:
        return IDLE
    late = u_w[s >= KICK_WINDOW]
    if late.size and float(late.max()) >= KICK_FRACTION * peak:
        return KICK
    if late.size and float(-late.min()) >= KICK_FRACTION * peak:
        return REVERSED
    return OTHER


STRATEGY_CASES = (f"v* {FIG6_SPEED}", "d_s/l 1.0")  # where the paper describes the wheel's strategy


def _strategy_config(case: str, quick: bool) -> ProblemConfig | None:
    for item in headline_search_configs(quick):
        if item.case == case and item.label == _wheel_label(1.0):
            return item.config
    return None


@dataclass(frozen=True)
class StrategyCase:
    """At one case, the eta_neg = 1 wheel's best optimum and its best of the kick shape (None if none)."""

    case: str
    config: ProblemConfig
    best: GaitResult | None
    best_index: int | None
    best_strategy: str | None
    kick: GaitResult | None
    kick_index: int | None
    n_kick: int  # converged results of the kick shape
    n_reversed: int = 0  # converged results of the reversed kick shape


def wheel_strategies(store: ResultStore | str | Path, quick: bool = False,
                     cases: Sequence[str] = STRATEGY_CASES) -> list[StrategyCase]:
    """The best optimum and the best kick-shaped optimum of the eta_neg = 1 wheel at each case searched."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    out = []
    for case in cases:
        config = _strategy_config(case, quick)
        if config is None:
            continue
        converged = [(r["index"], g) for r, g in search_results(store, config) if r["success"] and g is not None]
        converged.sort(key=lambda p: (p[1].cost_of_transport, p[0]))
        kicks = [(i, g) for i, g in converged if wheel_strategy(g) == KICK]
        best = converged[0] if converged else (None, None)
        kick = kicks[0] if kicks else (None, None)
        n_reversed = sum(wheel_strategy(g) == REVERSED for _, g in converged)
        out.append(StrategyCase(case, config, best[1], best[0], wheel_strategy(best[1]) if best[1] is not None else None,
                                kick[1], kick[0], len(kicks), n_reversed))
    return out


def wheel_strategy_table(store: ResultStore | str | Path, quick: bool = False) -> str:
    """Markdown: per case the best optimum's c_et and shape, the best kick-shaped optimum's c_et, and
    how much more it costs, with a sentence on the rule."""
    rows = []
    for sc in wheel_strategies(store, quick):
        best = sc.best.cost_of_transport if sc.best is not None else math.nan
        kick = sc.kick.cost_of_transport if sc.kick is not None else math.nan
        extra = f"{100 * (kick - best) / best:+.1f} %" if math.isfinite(kick) and math.isfinite(best) else "-"
        rows.append([sc.case, _fmt(best), sc.best_strategy or "-", _fmt(kick), str(sc.n_kick), extra, str(sc.n_reversed)])
    rule = (f"A profile counts as a kick before touchdown when its largest positive wheel torque in the last "
            f"{int(round(100 * (1 - KICK_WINDOW)))} % of the step is at least {int(100 * KICK_FRACTION)} % of its "
            "largest |u_w| over the step (10 kg wheel, eta_neg 1).")
    return "\n".join([rule, "", markdown_table(
        ["case", "best c_et", "best's shape", "best kick c_et", "kick-shaped results", "kick vs best",
         "reversed-kick results"], rows)])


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


def summaries(store: ResultStore | str | Path, quick: bool = False) -> dict[tuple[str, str], SearchSummary]:
    """``(case, variant) -> SearchSummary`` of every headline configuration (what the section shows)."""
    store = store if isinstance(store, ResultStore) else ResultStore(store)
    return {(i.case, i.label): search_summary(store, i.config) for i in headline_search_configs(quick)}


__all__ = ["CASES", "QUICK_SEEDS", "SearchCase", "StrategyCase", "best_search_result", "headline_search_configs",
           "plot_search_histograms", "plot_wheel_strategies", "run_headline_search", "search_section", "summaries",
           "wheel_strategies", "wheel_strategy", "wheel_strategy_table", "wheel_torque", "KICK", "REVERSED", "IDLE",
           "OTHER"]

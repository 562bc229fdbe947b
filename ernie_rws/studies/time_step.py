"""The time-step bound relaxed (issue 20, item 2): Fig. 7's long steps re-solved with h_max = 0.1 s.

At d_s / l 1.25 and 1.3 every case's Fig. 7 optimum sits on h = h_max (Table I's 0.05 s at N = 60, a
half step of 2.95 s), a bound PROBLEM.md gives only as an example. Raising h_max widens the feasible set
(a relaxation in the sense of :mod:`~ernie_rws.studies.relaxations`, upwards): each stored optimum of
Fig. 7 from d_s / l 1.0 upwards, under each rate rule, is re-solved from itself at h_max 0.1 s (scaled
with the grid) by :func:`~ernie_rws.studies.relaxations.relaxation_pass`. A relaxed optimum dearer than
its default is a local optimum the re-solve did not leave: :attr:`HmaxRow.excess` reports it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from ..config import RATE_RULES, ProblemConfig
from ..result import GaitResult
from .convergence import REFERENCE_N, time_step_bounds
from .execution.continuation import continuation_chain, cost_or_inf, solve_best
from .ordering import ORDERING_RTOL
from .paper import case_label, fig7
from .relaxations import relaxation_pass, relaxed
from .reporting.claims import H_MAX_RTOL, h_on_bound
from .reporting.markdown import markdown_table, number
from .seed_labels import SeedKind, label_kind, seed_label
from .storage.readback import kept_seed, reduction_percent
from .storage.store import ResultStore
from .study import Study

LONG_FROM = 1.0  # [-] d_s / l from which Fig. 7's optima are re-solved at the relaxed bound


def fig7_studies(N: int = REFERENCE_N, rules: Sequence[str] = RATE_RULES) -> list[Study]:
    """Fig. 7 optimised under each rate rule: the paper's study at N = 60; on another grid, with Table I's
    time-step bounds scaled to it (:func:`~ernie_rws.studies.convergence.time_step_bounds`)."""
    kw = {} if N == REFERENCE_N else {"N": N, **time_step_bounds(N)}
    return [fig7(rate_rule=rule, **kw) for rule in rules]


def relaxed_studies(studies: Sequence[Study], start: float = LONG_FROM) -> list[Study]:
    """``studies`` with h_max raised (0.1 s at N = 60, scaled with the grid) and only their values >= ``start``
    (their points are :func:`hmax_pairs`' relaxed ones; for the ordering pass's groups)."""
    return [replace(s, values=tuple(v for v in s.values if v >= start),
                    cases=tuple(replace(c, config=relaxed(c.config, "h_max")) for c in s.cases)) for s in studies]


def hmax_pairs(studies: Sequence[Study], start: float = LONG_FROM) -> list[list[ProblemConfig]]:
    """``[default, relaxed]`` for every point of ``studies`` at d_s / l >= ``start``: the relaxed point is
    the default with h_max raised to 0.1 s (N = 60; scaled with the grid), the groups of ``relaxation_pass``."""
    return [[c, relaxed(c, "h_max")] for s in studies for chain in s.chains() for c in chain
            if c.step_length is not None and c.step_length >= start]


def on_bound(result: GaitResult | None, rtol: float = H_MAX_RTOL) -> bool | None:
    """Whether a converged result's time step sits on its configuration's h_max (None: no converged result)."""
    if result is None or not result.success:
        return None
    return h_on_bound(result.h, result.config.h_max, rtol)


@dataclass(frozen=True)
class HmaxRow:
    """One point at both bounds: the stored default and relaxed optima (None where not converged) and
    the point mass's at the same (rule, d_s / l) for the reduction (None for the point mass itself)."""

    default: ProblemConfig
    default_result: GaitResult | None
    relaxed_result: GaitResult | None
    baseline: tuple[GaitResult | None, GaitResult | None] | None = None
    relaxed_seed: str | None = None  # the kind of seed whose relaxed result is kept ("own default": its default's optimum)

    @property
    def relaxed_h_max(self) -> float:
        """The raised bound [s]."""
        return relaxed(self.default, "h_max").h_max

    @property
    def costs(self) -> tuple[float, float]:
        """c_et at h_max and at the relaxed h_max [-] (inf where not converged)."""
        return cost_or_inf(self.default_result), cost_or_inf(self.relaxed_result)

    @property
    def excess(self) -> float:
        """(c_relaxed - c_default) / c_default [-]: above ORDERING_RTOL the relaxed optimum is a local one."""
        c0, c1 = self.costs
        return c1 / c0 - 1.0 if math.isfinite(c0) and math.isfinite(c1) else math.nan

    def reductions(self) -> tuple[float, float]:
        """The wheel's c_et reduction against the point mass at each bound [%] (nan where a side is missing)."""
        if self.baseline is None:
            return math.nan, math.nan
        out = []
        for mine, base in zip(self.costs, (cost_or_inf(b) for b in self.baseline)):
            out.append(reduction_percent(mine, base) if math.isfinite(mine) and math.isfinite(base) else math.nan)
        return out[0], out[1]


def hmax_rows(store: ResultStore, pairs: Sequence[Sequence[ProblemConfig]]) -> list[HmaxRow]:
    """The rows of :func:`hmax_table`, in the pairs' order; each wheel with its point mass's pair."""
    got = {d.key(): (store.get(d), store.get(r)) for d, r in pairs}
    point_masses = {(d.rate_rule, d.step_length, d.added_mass): d.key() for d, _ in pairs if not d.has_wheel}
    rows = []
    for default, target in pairs:
        base = point_masses.get((default.rate_rule, default.step_length, default.added_mass)) if default.has_wheel else None
        record = store.record(target)
        label = kept_seed(record) if record is not None and record.get("success") else None
        seed = None if label is None else "own default" if label == f"feasible:{default.key()}" else label_kind(label)
        rows.append(HmaxRow(default, *got[default.key()], got[base] if base is not None else None, seed))
    return rows


def _step(result: GaitResult | None) -> str:
    """``h [ms] (on its bound: *)`` of a converged result, ``-`` otherwise."""
    flag = on_bound(result)
    return "-" if flag is None else f"{1e3 * result.h:.2f}{' *' if flag else ''}"


def hmax_table(rows: Sequence[HmaxRow], rtol: float = ORDERING_RTOL) -> str:
    """Markdown: per (rule, d_s / l, case) c_et and h at each bound, the wheel's reduction at each, the excess."""
    body = []
    for r in rows:
        c0, c1 = r.costs
        r0, r1 = r.reductions()
        excess = r.excess
        flag = " (dearer: a local optimum)" if math.isfinite(excess) and excess > rtol else ""
        body.append([r.default.rate_rule, f"{r.default.step_length:g}", case_label(r.default), number(c0), _step(r.default_result),
                     number(c1), _step(r.relaxed_result), r.relaxed_seed or "-", number(r0, ".1f"), number(r1, ".1f"),
                     (f"{100 * excess:+.4f} %" if math.isfinite(excess) else "-") + flag])
    h0, h1 = rows[0].default.h_max, rows[0].relaxed_h_max
    header = ["rate rule", "d_s/l", "case", f"c_et (h_max {h0:g} s)", "h [ms]", f"c_et (h_max {h1:g} s)", "h [ms]", "kept from",
              f"reduction [%] (h_max {h0:g} s)", f"reduction [%] (h_max {h1:g} s)", "relaxed - default"]
    return markdown_table(header, body)


def chain_then_relax(chain: Sequence[ProblemConfig], store: ResultStore, solve, start: float = LONG_FROM) -> list[dict]:
    """A ``solve_chain`` of :func:`~ernie_rws.studies.execution.runner.run_chains`: the studies' continuation along
    ``chain``, then each of its points at d_s / l >= ``start`` re-solved at the raised h_max from its optimum."""
    outcomes = list(continuation_chain(chain, store, solve))
    for config in chain:
        if config.step_length is not None and config.step_length >= start:
            outcomes += relaxation_pass([config, relaxed(config, "h_max")], store, solve)
    return outcomes


def relaxed_neighbour_pass(chain: Sequence[ProblemConfig], store: ResultStore, solve) -> list[dict]:
    """From the longest step down, each point of ``chain`` (relaxed points of one case, along d_s / l) also
    re-solved from the next-longer step's stored optimum (``neighbour-after``); the cheaper kept, every
    attempt recorded, never the same attempt twice. A re-solve from a point's own default stays in that
    default's basin; this one reaches the basin its longer neighbour found at the raised bound."""
    label, outcomes = seed_label(SeedKind.NEIGHBOUR_AFTER), []
    for n in range(len(chain) - 2, -1, -1):
        after, record = store.get(chain[n + 1]), store.record(chain[n]) or {}
        attempts = list(record.get("attempts", []))
        if after is None or label in {str(a.get("seed", "")) for a in attempts}:
            continue
        found = solve_best(chain[n], [(label, after)], solve, attempts, current=store.get(chain[n]))
        if found.best is not None:
            store.put(found.best, attempts=attempts)
        else:
            store.put_infeasible(chain[n], record.get("status", "not converged"), last_iterate=found.last, attempts=attempts)
        outcomes += [{"key": chain[n].key(), "outcome": "improved", "status": st, "seed": lb} for lb, st in found.improved]
    return outcomes


def relaxed_chains(pairs: Sequence[Sequence[ProblemConfig]]) -> list[list[ProblemConfig]]:
    """The relaxed points of ``pairs`` as one chain per (case, rule), along d_s / l (for :func:`relaxed_neighbour_pass`)."""
    chains: dict[tuple, list[ProblemConfig]] = {}
    for _, target in pairs:
        chains.setdefault(target.replace(step_length=None).key(), []).append(target)
    return [sorted(c, key=lambda x: x.step_length) for c in chains.values()]

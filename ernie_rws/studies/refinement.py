"""The refine pass: the studies' contact-implicit optima re-solved on the hybrid transcription.

Every point of the paper's studies that a reduction is read from (the optimal gait, Figs. 5, 7 and
8) and of the formulation variants (a) and (b) has a hybrid counterpart (:func:`hybrid_study`: the
same cases on the hybrid transcription, N_h Hermite-Simpson intervals, its own store key through the
``transcription`` field). The hybrid transcription has no rate rule, so one hybrid point has a
source per rate rule its contact-implicit studies were optimised under: it is refined from each
stored optimum (:func:`~ernie_rws.solve.solve_hybrid`, seed label ``refined:<rule>:<key>:<sha>``) and
keeps the cheapest converged result (a point mass is also solved from each wheel's hybrid optimum with the
wheel dropped); every attempt is recorded, and a point none of whose attempts
converged is stored as not converged (with its status), never as an optimum. A point with no
converged source is left out (missing, not computed), unless it is a wheel whose bound has a hybrid
optimum: the ordering check then solves it from that optimum (the point mass's with the wheel idling),
and the report counts it apart (no contact-implicit source).

The task of the pass is one group (:func:`refine_groups`): the point mass and the wheels measured
against it at one axis value, so that the orderings physics guarantees are checked on the hybrid
results where they are made (:func:`refine_group`): a wheel costs no more than its point mass (the
point-mass gait with the wheel idling is a feasible wheel gait of the same cost) and no more than
the same wheel with less regeneration. A wheel that breaks one is solved again from the bound's
hybrid optimum; what stays broken is reported (:func:`~ernie_rws.studies.ordering.ordering_violations`
on the hybrid studies). A re-run tries only the (point, seed) pairs not tried before, so it resumes.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numpy as np

from ..config import ProblemConfig
from ..errors import ConfigError, SolveError
from ..model import model_of
from ..result import GaitResult
from ..robot import WHEEL
from ..solve import hybrid_config, solve_hybrid
from ..transcription.hybrid import DEFAULT_INTERVALS, double_support
from .execution.continuation import Solve, cost_or_inf
from .optima import search_summary
from .ordering import ORDERING_RTOL, REGENERATION_COSTS_MORE, WHEEL_ABOVE_POINT_MASS, ordering_groups
from .seed_labels import SeedKind, seed_label
from .sensitivity import Variant
from .storage.records import attempt_record
from .storage.store import ResultStore
from .study import Study, without_covered

REFINE_INTERVALS = DEFAULT_INTERVALS  # N_h of the full pass
QUICK_REFINE_INTERVALS = 10  # N_h of the quick pass (CI)
REFINED_STUDIES = ("optimal", "fig5", "fig7", "fig8")  # the paper's studies a reduction is read from
# the formulation variants re-optimised on the hybrid transcription: (field, value)
REFINED_VARIANTS = (("wheel_reduction", 91.0), ("ra_over_kt2", 100.0), ("ra_over_kt2", 200.0))
NO_SEED = "no converged source"  # outcome of a point none of whose sources converged


def hybrid_study(study: Study, intervals: int) -> Study:
    """``study`` on the hybrid transcription: the same name, axis, values and cases, every case's
    configuration its hybrid counterpart on ``intervals`` intervals (:func:`~ernie_rws.solve.hybrid_config`)."""
    cases = tuple(dataclasses.replace(c, config=hybrid_config(c.config, intervals)) for c in study.cases)
    return dataclasses.replace(study, cases=cases)


def refined_studies(studies: Sequence[Study], intervals: int) -> list[Study]:
    """The hybrid counterparts of the paper's studies a reduction is read from (:data:`REFINED_STUDIES`)."""
    return [hybrid_study(s, intervals) for s in studies if s.name in REFINED_STUDIES]


def refined_variants(variants: Sequence[Variant], intervals: int) -> list[Variant]:
    """The formulation variants (a) and (b) of :data:`REFINED_VARIANTS`, their studies on the hybrid transcription."""
    chosen = [v for v in variants if (v.parameter, v.value) in REFINED_VARIANTS]
    return [dataclasses.replace(v, optimal=hybrid_study(v.optimal, intervals),
                                long_step=None if v.long_step is None else hybrid_study(v.long_step, intervals))
            for v in chosen]


def source_map(pairs: Sequence[tuple[Study, Sequence[Study]]], intervals: int) -> dict[str, list[ProblemConfig]]:
    """hybrid key -> the contact-implicit configurations it is refined from: for each (study, sources),
    the same case and axis value in each source study (the study under each rate rule that was run)."""
    out: dict[str, list[ProblemConfig]] = {}
    for study, sources in pairs:
        hybrid = hybrid_study(study, intervals)
        for case, hcase in zip(study.cases, hybrid.cases, strict=True):
            for value in study.values:
                key = hybrid.config(hcase, value).key()
                for source in sources:
                    config = source.config(source.case(case.label), value)
                    if all(config.key() != c.key() for c in out.setdefault(key, [])):
                        out[key].append(config)
    return out


def refine_groups(hybrid_studies: Sequence[Study]) -> list[list[ProblemConfig]]:
    """The pass's tasks: the ordering groups of the hybrid studies (point mass first, then the wheels by
    eta_neg rising), and each point of a case outside every group alone; no point in two tasks."""
    groups = ordering_groups(hybrid_studies)
    grouped = {c.key() for g in groups for c in g}
    alone = [[s.config(c, v)] for s in hybrid_studies for c in s.cases for v in s.values
             if s.config(c, v).key() not in grouped]
    return without_covered(groups + alone)


# -- seeds ---------------------------------------------------------------------------------
def as_robot(result: GaitResult, config: ProblemConfig) -> GaitResult:
    """A hybrid gait as a gait of ``config``'s robot: a point-mass gait with the wheel idling (no
    torque, no absolute spin: the wheel's relative rate is minus the pitch rate), a wheel gait with
    the wheel dropped, any other as it is."""
    if (WHEEL in result.coordinate_names) == config.has_wheel:
        return result
    if config.has_wheel:
        names = model_of(config).coordinate_names
        ip = result.coordinate_names.index("pitch")

        def add(x: np.ndarray, start: float = 0.0) -> np.ndarray:
            x = np.atleast_2d(x)
            return np.column_stack([x, -(x[:, ip] - start)])

        impact = None if result.impact is None else {**result.impact, "v_plus": add(result.impact["v_plus"])[0],
                                                     "a": add(result.impact["a"])}
        return dataclasses.replace(result, q=add(result.q, result.q[0, ip]), v=add(result.v),
                                   u=np.column_stack([result.u, np.zeros(len(result.u))]), coordinate_names=tuple(names),
                                   actuator_names=(*result.actuator_names, WHEEL), impact=impact, duals=None)
    keep = [j for j, n in enumerate(result.coordinate_names) if n != WHEEL]
    ku = [j for j, n in enumerate(result.actuator_names) if n != WHEEL]
    impact = None if result.impact is None else {**result.impact, "v_plus": result.impact["v_plus"][keep],
                                                 "a": result.impact["a"][:, keep]}
    return dataclasses.replace(result, q=result.q[:, keep], v=result.v[:, keep], u=result.u[:, ku],
                               coordinate_names=tuple(result.coordinate_names[j] for j in keep),
                               actuator_names=tuple(result.actuator_names[j] for j in ku), impact=impact, duals=None)


def refined_label(source: ProblemConfig, store: ResultStore) -> str:
    """The seed label of a refinement from a stored contact-implicit optimum: ``refined:<rate rule>:<key>:<sha>``,
    the last field the first 12 hex digits of its gait file's SHA-256, so that a source improved later (a
    later ordering pass, a search) is refined again on a re-run, and an unchanged one is not."""
    digest = str((store.record(source) or {}).get("gait_sha256", ""))[:12]
    return seed_label(SeedKind.REFINED, source.rate_rule, source.key(), digest)


def bound_label(bound: ProblemConfig) -> str:
    """The seed label of a re-solve from the hybrid optimum of an ordering's bound."""
    kind = SeedKind.IDLE_WHEEL if not bound.has_wheel else SeedKind.CROSS
    return seed_label(kind, bound.key())


def hybrid_solve(config: ProblemConfig, seed: GaitResult | None = None, feasible: bool = False) -> GaitResult:
    """The pass's default optimiser: :func:`~ernie_rws.solve.solve_hybrid` waiting for the compiled library
    (``feasible``: the seed is a feasible point of the problem; a solve of the pass takes this keyword)."""
    return solve_hybrid(config, seed, wait=True, feasible=feasible)


def _attempt(config: ProblemConfig, label: str, seed: GaitResult, solve: Solve, attempts: list[dict],
             **kw) -> GaitResult | None:
    """One solve of ``config`` from ``seed``, recorded in ``attempts``; a seed the transcription refuses
    (a double-support phase) is recorded as an attempt that did not converge."""
    try:
        result = solve(config, seed=seed, **kw)
    except SolveError as exc:
        attempts.append({"seed": label, "success": False, "status": f"seed refused: {exc}", "cost_of_transport": None})
        return None
    attempts.append(attempt_record(result, seed=label))
    return result


@dataclasses.dataclass
class _Point:
    """One hybrid point of a task: its attempts so far (labels tried), its best converged result and
    its last unconverged one (for the record)."""

    config: ProblemConfig
    attempts: list[dict]
    best: GaitResult | None
    last: GaitResult | None = None
    n_stored_attempts: int = 0

    @property
    def tried(self) -> set[str]:
        return {str(a.get("seed", "")) for a in self.attempts}

    def offer(self, result: GaitResult | None) -> bool:
        if result is None:
            return False
        if not result.success:
            self.last = result
            return False
        if cost_or_inf(result) < cost_or_inf(self.best):
            self.best = result
            return True
        return False

    def save(self, store: ResultStore) -> str | None:
        """Store what changed (new attempts); returns the outcome."""
        if len(self.attempts) == self.n_stored_attempts:
            return None
        self.n_stored_attempts = len(self.attempts)
        if self.best is not None:
            store.put(self.best, attempts=self.attempts)
            return "solved"
        status = self.last.status if self.last is not None else self.attempts[-1].get("status", "not converged")
        last = self.last if self.last is not None else store.get(self.config, infeasible=True)
        store.put_infeasible(self.config, status, last_iterate=last, attempts=self.attempts)
        return "not converged"


def refine_group(group: Sequence[ProblemConfig], store: ResultStore, solve: Solve, *,
                 sources: dict[str, list[ProblemConfig]]) -> list[dict]:
    """One task of the refine pass (:func:`refine_groups`), the ``solve_chain`` of
    :func:`~ernie_rws.studies.execution.runner.run_chains`: refine each point from every stored converged
    contact-implicit optimum of its ``sources`` not tried before, keep the cheapest; the point mass also
    from each wheel's hybrid optimum (:func:`_cross_seed_point_mass`); then make the orderings hold within
    the group (:func:`_order`). Returns one ``{key, outcome, ...}`` per point.
    """
    points, outcomes = {}, []
    for config in group:
        record = store.record(config) or {}
        p = _Point(config, list(record.get("attempts", [])), store.get(config), n_stored_attempts=len(record.get("attempts", [])))
        points[config.key()] = p
        found = False
        for source in sources.get(config.key(), []):
            seed = store.get(source)
            if seed is None:
                continue
            found = True
            label = refined_label(source, store)
            if label not in p.tried:
                p.offer(_attempt(config, label, seed, solve, p.attempts))
        outcome = p.save(store)
        if outcome is None and not found and not store.has(config):
            outcome = NO_SEED
        outcomes.append({"key": config.key(), "outcome": outcome or "skipped"})
    outcomes += _cross_seed_point_mass(group, points, store, solve)
    outcomes += _order(group, points, store, solve)
    return outcomes


def _cross_seed_point_mass(group: Sequence[ProblemConfig], points: dict[str, _Point], store: ResultStore,
                           solve: Solve) -> list[dict]:
    """The group's point mass solved again from each wheel's hybrid optimum with the wheel dropped (once per
    pair), the cheapest kept: a refinement can end in a poor local optimum that no ordering reveals (measured:
    the point mass at d_s/l 1.0, R_a/k_t^2 = 100, refined from its contact-implicit optimum 0.3924, from the
    wheel's hybrid gait 0.1654)."""
    outcomes = []
    for target in (c for c in group if not c.has_wheel):
        p = points[target.key()]
        for other in (c for c in group if c.has_wheel):
            w = points[other.key()].best
            label = seed_label(SeedKind.CROSS, other.key())
            if w is None or p.best is None or label in p.tried:
                continue
            if p.offer(_attempt(target, label, as_robot(w, target), solve, p.attempts)):
                outcomes.append({"key": target.key(), "outcome": "improved", "seed": label})
        p.save(store)
    return outcomes


def _bounds(group: Sequence[ProblemConfig], target: ProblemConfig) -> list[tuple[ProblemConfig, str]]:
    """The points of ``group`` whose cost bounds ``target``'s, and the rule: its point mass (the group's
    point without a wheel) and the same wheel with less regeneration."""
    if not target.has_wheel:
        return []
    return [(c, WHEEL_ABOVE_POINT_MASS if not c.has_wheel else REGENERATION_COSTS_MORE) for c in group
            if c is not target and (not c.has_wheel or c.eta_neg_wheel < target.eta_neg_wheel)]


def _order(group: Sequence[ProblemConfig], points: dict[str, _Point], store: ResultStore, solve: Solve) -> list[dict]:
    """Each wheel (in the group's order: eta_neg rising) whose result costs more than a bound's, or did not
    converge where the bound did, is solved again from that bound's hybrid optimum (once per pair); if it
    is still above the bound, once more from the same gait as a feasible start (``solve(..., feasible=True)``:
    the bound's gait, the wheel idling for a point mass, is a feasible point of the wheel's problem at the
    bound's cost, and a solve from the interior can end in another local optimum above it)."""
    outcomes = []
    for target in group:
        p = points[target.key()]
        for bound, rule in _bounds(group, target):
            for kind, kw in ((bound_label(bound), {}), (seed_label(SeedKind.FEASIBLE, bound.key()), {"feasible": True})):
                b = points[bound.key()].best
                if b is None or cost_or_inf(p.best) <= b.cost_of_transport * (1 + ORDERING_RTOL) or kind in p.tried:
                    continue
                if p.offer(_attempt(target, kind, as_robot(b, target), solve, p.attempts, **kw)):
                    outcomes.append({"key": target.key(), "outcome": "improved", "seed": kind, "rule": rule})
        p.save(store)
    return outcomes


def refine_pass_tasks(pairs: Sequence[tuple[Study, Sequence[Study]]], intervals: int):
    """``(groups, solve_chain)`` of the refine pass over ``pairs`` (a study and its sources under each
    rate rule): the tasks for :func:`~ernie_rws.studies.execution.runner.run_chains` and the picklable task function."""
    hybrid = [hybrid_study(s, intervals) for s, _ in pairs]
    return refine_groups(hybrid), functools.partial(refine_group, sources=source_map(pairs, intervals))


def rule_pairs(studies: Sequence[Study], rule_studies: Sequence[Study] = ()) -> list[tuple[Study, list[Study]]]:
    """Each study with its sources: itself and the study of the same name optimised under each other rate
    rule that was run (a hybrid point is seeded from each)."""
    by_name = {s.name: s for s in rule_studies}
    return [(s, [s] + ([by_name[s.name]] if s.name in by_name else [])) for s in studies]


# -- the census on the hybrid transcription ----------------------------------------------------
CENSUS_LABEL = "census"  # seed label of a refined census optimum: census:<source key>:<seed index>


def refine_search(store: ResultStore, sources: Sequence[ProblemConfig], intervals: int = REFINE_INTERVALS, *,
                  cross: Sequence[ProblemConfig] = (), solve: Solve = hybrid_solve, progress=None) -> dict[str, int]:
    """The census of local optima on the hybrid transcription: every distinct local optimum of each
    configuration's stored multi-start search, re-solved on its hybrid counterpart.

    ``sources``: configurations of one hybrid problem (a variant under each rate rule: the hybrid
    transcription has none, so they share :func:`~ernie_rws.solve.hybrid_config`) whose stored searches
    (:meth:`ResultStore.search_records`) are clustered (:func:`~.optima.search_summary`); each distinct
    optimum's cheapest member seeds one hybrid solve. ``cross``: configurations of other robots whose
    optima also seed it, as its robot (:func:`as_robot`: a wheel's optimum with the wheel dropped seeds
    the point mass). Each hybrid result, converged or not, is stored as a seed of the hybrid configuration's
    own search (:meth:`ResultStore.put_search`, label ``census:<source key>:<seed index>``), so that
    ``search_summary(store, hybrid)`` counts the hybrid optima. An optimum with a double-support phase seeds
    nothing (the hybrid transcription has one single-support phase). A re-run solves only the seeds not stored.
    Returns the number of solves made, by hybrid key.
    """
    targets: dict[str, ProblemConfig] = {}
    for src in sources:
        h = hybrid_config(src, intervals)
        targets.setdefault(h.key(), h)
    if len(targets) != 1:
        raise ConfigError("sources", f"{len(targets)} hybrid problems ({', '.join(sorted(targets))})",
                          "configurations of one hybrid problem (one variant under each rate rule)")
    (target,) = targets.values()
    records = store.search_records(target)
    done = {r["seed"]["label"] for r in records}
    index = 1 + max((r["index"] for r in records), default=-1)
    solved = 0
    for src in (*sources, *cross):
        for optimum in search_summary(store, src).optima:
            seed_index = optimum.indices[0]
            label = f"{CENSUS_LABEL}:{src.key()}:{seed_index}"
            if label in done:
                continue
            source = store.search_result(src, seed_index)
            if double_support(source):  # the hybrid transcription models one single-support phase: no seed
                continue
            result = solve(target, as_robot(source, target))
            store.put_search(result, index, {"label": label, "params": {"source": src.key(), "seed_index": seed_index,
                                                                          "rate_rule": src.rate_rule,
                                                                          "source_cost": optimum.cost}})
            if progress:
                progress(f"{target.key()} #{index} from {label}: {result.status}, c_et {result.cost_of_transport:.5f}")
            index, solved = index + 1, solved + 1
            done.add(label)
    return {target.key(): solved}


__all__ = ["CENSUS_LABEL", "NO_SEED", "QUICK_REFINE_INTERVALS", "REFINED_STUDIES", "REFINED_VARIANTS", "REFINE_INTERVALS",
           "as_robot", "hybrid_solve", "hybrid_study", "refine_group", "refine_groups", "refine_pass_tasks", "refine_search", "refined_studies",
           "refined_variants", "rule_pairs", "source_map"]

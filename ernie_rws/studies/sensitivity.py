"""Sensitivity of the headline claims to the numbers the paper leaves open (PROBLEM.md).

The headline claims are the c_et reduction by a 10 kg, 100 % regenerative wheel against a 10 kg
point mass (a) at the optimal gait (speed and step length free) and (b) at normalized step length
1.0. Each :class:`Variant` changes one configuration field - the motor's R_a / k_t^2
(``ra_over_kt2``, default 319 W/(N m)^2), the efficiency of positive work (``eta_pos``, default 1)
or the clearance scale k (``clearance_scale``, default 2) - and carries the small studies (point
mass and wheel chains only) that recompute the claims; they run into the same store as the paper's
studies (their configurations, hence keys, differ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .figures import Reduction, pair_reduction, read_point, wheel_case
from .paper import fig7, optimal_speed
from .store import ResultStore
from .sweep import Case, Study

# field -> values tried (the default of each is in the paper's studies)
PARAMETERS: dict[str, tuple[float, ...]] = {"ra_over_kt2": (200.0, 350.0), "eta_pos": (1.25,), "clearance_scale": (1.0, 3.0)}
QUICK_PARAMETERS: dict[str, tuple[float, ...]] = {"ra_over_kt2": (200.0,), "eta_pos": (1.25,), "clearance_scale": (3.0,)}
DEFAULTS = {"ra_over_kt2": 319.0, "eta_pos": 1.0, "clearance_scale": 2.0}
NAMES = {"ra_over_kt2": "R_a / k_t^2", "eta_pos": "eta_pos", "clearance_scale": "clearance scale k"}
UNITS = {"ra_over_kt2": " W/(N m)^2", "eta_pos": "", "clearance_scale": ""}
LONG_STEP = 1.0  # normalized step length of claim (b)
LONG_STEP_CHAIN = (0.6, LONG_STEP)  # continuation towards it (points of the Fig. 7 grid)


@dataclass(frozen=True)
class Variant:
    """One configuration field set to ``value``; ``studies`` recompute the headline claims.

    studies: an ``optimal`` study (claim a) and, unless only the optimal claim is recomputed, a
    ``long-step`` study along LONG_STEP_CHAIN (claim b); each with a point-mass and a wheel case.
    """

    parameter: str
    value: float
    studies: tuple[Study, ...]

    @property
    def label(self) -> str:
        return f"{NAMES.get(self.parameter, self.parameter)} = {self.value:g}{UNITS.get(self.parameter, '')}"

    @property
    def overrides(self) -> dict[str, float]:
        return {self.parameter: self.value}

    def study(self, kind: str) -> Study | None:
        """The variant's ``"optimal"`` or ``"long-step"`` study, if it has one."""
        return next((s for s in self.studies if s.name.split("[")[0] == kind), None)


def _headline_cases(study: Study) -> tuple[Case, ...]:
    """The 10 kg, eta_neg 1 wheel case of a study and its baseline."""
    wheel = wheel_case(study, 1.0, 10.0)
    return (study.case(wheel.baseline), wheel)


def variant_studies(parameter: str, value: float, quick: bool = False, long_step: bool = True) -> tuple[Study, ...]:
    """The studies of one variant: the optimal gait and (``long_step``) the chain to d_s/l = 1.0."""
    tag = f"[{parameter}={value:g}]"
    optimal = optimal_speed(quick, **{parameter: value})
    studies = [replace(optimal, name=f"optimal{tag}", cases=_headline_cases(optimal),
                       title=f"{optimal.title}, {parameter} = {value:g}")]
    if long_step:
        steps = fig7(quick, **{parameter: value})
        studies.append(Study(f"long-step{tag}", "step-length", LONG_STEP_CHAIN, _headline_cases(steps),
                             f"c_et towards d_s/l = {LONG_STEP:g}, {parameter} = {value:g}"))
    return tuple(studies)


def sensitivity_variants(quick: bool = False, long_step: bool = False) -> list[Variant]:
    """The variants of the sensitivity table.

    Full: R_a / k_t^2 in {200, 350}, eta_pos in {1.25}, k in {1, 3}; quick (CI): one value per
    field. Both recompute the optimal-gait claim, and with ``long_step`` the claim at d_s/l = 1 (two
    chains more per variant; the full reproduction does, the quick one does not).
    """
    params = QUICK_PARAMETERS if quick else PARAMETERS
    return [Variant(p, v, variant_studies(p, v, quick, long_step=long_step)) for p, values in params.items() for v in values]


def sensitivity_studies(variants: list[Variant]) -> list[Study]:
    """Every study of the variants, to run."""
    return [s for v in variants for s in v.studies]


# ----------------------------------------------------------------------------- the headline claims


def optimal_reduction(store: ResultStore, study: Study | None) -> Reduction | None:
    """Claim (a): the wheel's reduction at the optimal gait; None if the study has no such case."""
    if study is None or wheel_case(study) is None:
        return None
    case = wheel_case(study)
    base = study.case(case.baseline)
    value = study.values[0]
    return pair_reduction(read_point(store, case, value, study.config(case, value)),
                          read_point(store, base, value, study.config(base, value)))


def step_reduction(store: ResultStore, study: Study | None, step: float = LONG_STEP) -> Reduction | None:
    """Claim (b): the wheel's reduction at normalized step ``step``; None if the study does not
    hold that step (or that wheel)."""
    if study is None or wheel_case(study) is None or study.axis != "step-length":
        return None
    value = next((v for v in study.values if math.isclose(v, step, abs_tol=1e-9)), None)
    if value is None:
        return None
    case = wheel_case(study)
    base = study.case(case.baseline)
    return pair_reduction(read_point(store, case, value, study.config(case, value)),
                          read_point(store, base, value, study.config(base, value)))


@dataclass(frozen=True)
class SensitivityRow:
    """The headline claims under one set of parameters (None: the claim is not part of that run)."""

    label: str
    parameters: dict[str, float]
    optimal: Reduction | None
    long_step: Reduction | None


def sensitivity_rows(store: ResultStore, variants: list[Variant], studies: list[Study]) -> list[SensitivityRow]:
    """One row for the default parameters (from the paper's ``optimal`` and ``fig7`` studies), then
    one per variant."""
    by_name = {s.name: s for s in studies}
    rows = [SensitivityRow("default", dict(DEFAULTS), optimal_reduction(store, by_name.get("optimal")),
                           step_reduction(store, by_name.get("fig7")))]
    for v in variants:
        rows.append(SensitivityRow(v.label, {**DEFAULTS, **v.overrides}, optimal_reduction(store, v.study("optimal")),
                                   step_reduction(store, v.study("long-step"))))
    return rows

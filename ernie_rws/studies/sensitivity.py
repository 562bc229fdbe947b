"""Sensitivity of the headline claims to the numbers the paper leaves open (PROBLEM.md).

The headline claims are the c_et reduction by a 10 kg, 100 % regenerative wheel against a 10 kg
point mass (a) at the optimal gait (speed and step length free) and (b) at normalized step length
1.0. Each :class:`Variant` changes one configuration field - the motor's R_a / k_t^2
(``ra_over_kt2``, default 319 W/(N m)^2), the efficiency of positive work (``eta_pos``, default 1)
or the clearance scale k (``clearance_scale``, default 2) - and carries the small studies (point
mass and wheel chains only) that recompute the claims; they run into the same store as the paper's
studies (their configurations, hence keys, differ).

The formulation variants (issue 10, item 7; :func:`formulation_variants`) are Variants too, each
labelled: (a) one gear ratio for every motor (the wheel's N_r 91 instead of 45.5), (b) R_a / k_t^2
from 100 to 600 W/(N m)^2, (c) a wheel of larger radius (inertia) at the same mass, (d) no minimum
normal force, (e) regenerating limb motors, (f) the rate rule w_i = v_i. A variant that changes the
wheel only (``wheel_only``) keeps the point-mass baseline at the default configuration, whose
results the paper's studies hold.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..config import ProblemConfig
from .paper import LONG_STEP, fig7, optimal_speed
from .storage.readback import Reduction, optimal_reduction, step_reduction, wheel_case
from .storage.store import ResultStore
from .study import Case, Study

# field -> values tried (the default of each is in the paper's studies)
PARAMETERS: dict[str, tuple[float, ...]] = {"ra_over_kt2": (200.0, 350.0), "eta_pos": (1.25,), "clearance_scale": (1.0, 3.0)}
QUICK_PARAMETERS: dict[str, tuple[float, ...]] = {"ra_over_kt2": (200.0,), "eta_pos": (1.25,), "clearance_scale": (3.0,)}
DEFAULTS = {name: getattr(ProblemConfig(), name) for name in PARAMETERS}  # the configuration's own defaults
NAMES = {"ra_over_kt2": "R_a / k_t^2", "eta_pos": "eta_pos", "clearance_scale": "clearance scale k"}
UNITS = {"ra_over_kt2": " W/(N m)^2", "eta_pos": "", "clearance_scale": ""}
LONG_STEP_CHAIN = (0.6, LONG_STEP)  # continuation towards claim (b)'s step (points of the Fig. 7 grid)


def _text(value) -> str:
    return f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


@dataclass(frozen=True)
class Variant:
    """One configuration field set to ``value`` (a number or a string); ``studies`` recompute the
    headline claims.

    optimal: the study of claim (a); long_step: unless only the optimal claim is recomputed, the
    study along LONG_STEP_CHAIN of claim (b); each with a point-mass and a wheel case.
    name: a label of its own (the formulation variants), else ``parameter = value``; wheel_only: the
    point-mass baseline keeps the default configuration (the field concerns the wheel alone).
    """

    parameter: str
    value: float | str
    optimal: Study  # claim (a)
    long_step: Study | None = None  # claim (b), None when only the optimal claim is recomputed
    name: str = ""
    wheel_only: bool = False

    @property
    def studies(self) -> tuple[Study, ...]:
        """The variant's studies, to run."""
        return (self.optimal,) if self.long_step is None else (self.optimal, self.long_step)

    @property
    def label(self) -> str:
        if self.name:
            return self.name
        return f"{NAMES.get(self.parameter, self.parameter)} = {_text(self.value)}{UNITS.get(self.parameter, '')}"

    @property
    def overrides(self) -> dict[str, float | str]:
        return {self.parameter: self.value}

    def study(self, kind: str) -> Study | None:
        """The variant's ``"optimal"`` or ``"long-step"`` study, if it has one."""
        return {"optimal": self.optimal, "long-step": self.long_step}[kind]


def _headline_cases(study: Study, default: Study | None = None) -> tuple[Case, ...]:
    """The 10 kg, eta_neg 1 wheel case of a study and its baseline (from ``default``, if given)."""
    wheel = wheel_case(study, 1.0, 10.0)
    return ((default or study).case(wheel.baseline), wheel)


def variant_studies(parameter: str, value: float | str, quick: bool = False, long_step: bool = True,
                    wheel_only: bool = False) -> tuple[Study, Study | None]:
    """The studies of one variant: the optimal gait and (``long_step``) the chain to d_s/l = 1.0;
    ``wheel_only``: the point-mass baseline at the default configuration."""
    tag = f"[{parameter}={_text(value)}]"
    optimal = optimal_speed(quick, **{parameter: value})
    optimal = replace(optimal, name=f"optimal{tag}",
                      cases=_headline_cases(optimal, optimal_speed(quick) if wheel_only else None),
                      title=f"{optimal.title}, {parameter} = {_text(value)}")
    if not long_step:
        return optimal, None
    steps = fig7(quick, **{parameter: value})
    return optimal, Study(f"long-step{tag}", "step-length", LONG_STEP_CHAIN,
                          _headline_cases(steps, fig7(quick) if wheel_only else None),
                          f"c_et towards d_s/l = {LONG_STEP:g}, {parameter} = {_text(value)}")


def sensitivity_variants(quick: bool = False, long_step: bool = False) -> list[Variant]:
    """The variants of the sensitivity table.

    Full: R_a / k_t^2 in {200, 350}, eta_pos in {1.25}, k in {1, 3}; quick (CI): one value per
    field. Both recompute the optimal-gait claim, and with ``long_step`` the claim at d_s/l = 1 (two
    chains more per variant; the full reproduction does, the quick one does not).
    """
    params = QUICK_PARAMETERS if quick else PARAMETERS
    return [Variant(p, v, *variant_studies(p, v, quick, long_step=long_step)) for p, values in params.items() for v in values]


def sensitivity_studies(variants: list[Variant]) -> list[Study]:
    """Every study of the variants, to run."""
    return [s for v in variants for s in v.studies]


@dataclass(frozen=True)
class SensitivityRow:
    """The headline claims under one set of parameters (None: the claim is not part of that run)."""

    label: str
    parameters: dict[str, float | str]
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


# (label, field, value, wheel only) of issue 10, item 7; the default of each field is the paper's row
FORMULATION: tuple[tuple[str, str, float | str, bool], ...] = (
    ("(a) one N_r for every motor: wheel 91:1", "wheel_reduction", 91.0, True),
    ("(b) R_a/k_t^2 = 100 W/(N m)^2", "ra_over_kt2", 100.0, False),
    ("(b) R_a/k_t^2 = 200 W/(N m)^2", "ra_over_kt2", 200.0, False),
    ("(b) R_a/k_t^2 = 450 W/(N m)^2", "ra_over_kt2", 450.0, False),
    ("(b) R_a/k_t^2 = 600 W/(N m)^2", "ra_over_kt2", 600.0, False),
    ("(c) wheel radius 0.15 m (2.25x inertia)", "wheel_radius", 0.15, True),
    ("(c) wheel radius 0.2 m (4x inertia)", "wheel_radius", 0.2, True),
    ("(d) no minimum normal force", "lambda_min", 0.0, False),
    ("(e) limb motors regenerate 50 %", "eta_neg_limbs", 0.5, False),
    ("(f) rate rule w_i = v_i", "rate_rule", "backward-euler", False),
)
QUICK_FORMULATION = ("wheel_reduction", "lambda_min", "rate_rule")  # fields of the quick subset (optimal gait only)


def formulation_variants(quick: bool = False) -> list[Variant]:
    """The labelled formulation variants of issue 10, item 7, each at the optimal gait and at
    d_s/l 1.0 (eta_neg 1); quick (CI): one variant each of (a), (d) and (f) at N = 30, optimal gait only."""
    rows = [r for r in FORMULATION if not quick or r[1] in QUICK_FORMULATION]
    return [Variant(field, value, *variant_studies(field, value, quick, long_step=not quick, wheel_only=wheel_only),
                    name=label, wheel_only=wheel_only) for label, field, value, wheel_only in rows]

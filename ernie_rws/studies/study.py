"""Studies: cases (a curve each) swept along one axis, and the one table of those axes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from ..config import ProblemConfig, mass_for_ratio
from ..errors import ConfigError
from ..robot import BODY_MASS, LEG_MASS


@dataclass(frozen=True)
class Axis:
    """One axis a study sweeps: its name, its figure label and its symbol in tables."""

    name: str
    label: str  # the figures' axis label, with units
    symbol: str  # the tables' column head


# the one home of the axes: name -> Axis (see apply_axis for what each sets)
AXES = {a.name: a for a in (
    Axis("speed", "normalized speed v / sqrt(g l) [-]", "v*"),
    Axis("step-length", "normalized step length d_s / l [-]", "d_s/l"),
    Axis("mass-ratio", "body-to-leg mass ratio [-]", "body/leg"),
    Axis("wheel-mass", "added mass [kg]", "mass"),
)}


def apply_axis(config: ProblemConfig, axis: str, value: float) -> ProblemConfig:
    """The configuration at ``value`` along ``axis``.

    speed: fixed normalized speed (step length free); step-length: fixed normalized step length
    (speed free); mass-ratio: body-to-leg mass ratio (a point mass at the hip on the base biped,
    Fig. 4); wheel-mass: the added mass of the wheel or point mass [kg].
    """
    if axis == "speed":
        return replace(config, speed=float(value), step_length=None)
    if axis == "step-length":
        return replace(config, step_length=float(value), speed=None)
    if axis == "mass-ratio":
        mass = round(mass_for_ratio(float(value)), 9)  # [kg]; 23.6 / 5 gives 10 kg, not 10.000000000000002
        if mass < -1e-9:
            raise ConfigError("mass-ratio", value, f">= {BODY_MASS / LEG_MASS:.2f} (the base biped's ratio)")
        return replace(config, robot="point-mass", added_mass=max(mass, 0.0) + 0.0)  # + 0.0: never -0.0 (another key)
    if axis == "wheel-mass":
        return replace(config, added_mass=float(value))
    raise ConfigError("axis", axis, f"one of {list(AXES)}")


def axis_position(config: ProblemConfig) -> float:
    """Where a configuration sits along whichever axis its chain varies (speed, step length, else the
    added mass): only for trends along a chain, so any monotone measure does."""
    if config.speed is not None:
        return config.speed
    if config.step_length is not None:
        return config.step_length
    return config.added_mass


@dataclass(frozen=True)
class Case:
    """One curve of a figure: a label, a configuration template and, for a reduction, its baseline."""

    label: str
    config: ProblemConfig
    baseline: str | None = None


@dataclass(frozen=True)
class Study:
    """Cases swept along one axis; each case is one continuation chain."""

    name: str
    axis: str
    values: tuple[float, ...]
    cases: tuple[Case, ...]
    title: str = ""

    def __post_init__(self):
        if self.axis not in AXES:
            raise ConfigError("axis", self.axis, f"one of {list(AXES)}")
        if len(self.values) == 0:
            raise ConfigError("values", self.values, "at least one value along the axis")

    def config(self, case: Case, value: float) -> ProblemConfig:
        return apply_axis(case.config, self.axis, value)

    def chains(self) -> list[list[ProblemConfig]]:
        """One chain per case, ordered along the axis from the start value."""
        return [[self.config(case, v) for v in self.values] for case in self.cases]

    def case(self, label: str) -> Case:
        for c in self.cases:
            if c.label == label:
                return c
        raise ConfigError("case", label, f"one of {[c.label for c in self.cases]}")

    def baselines(self) -> list[str]:
        """The labels of the cases others are measured against, in order."""
        return list(dict.fromkeys(c.baseline for c in self.cases if c.baseline is not None))

    def wheels_against(self, baseline: str) -> list[Case]:
        """The wheel cases measured against ``baseline``, in the study's order."""
        return [c for c in self.cases if c.baseline == baseline and c.config.has_wheel]


def without_covered(groups: Sequence[Sequence[ProblemConfig]]) -> list[list[ProblemConfig]]:
    """``groups`` without any whose points another group holds (for equal ones, the later), in order."""
    keys = [frozenset(c.key() for c in g) for g in groups]
    return [list(g) for i, g in enumerate(groups)
            if not any(keys[i] < keys[j] or (keys[i] == keys[j] and j < i) for j in range(len(groups)) if j != i)]

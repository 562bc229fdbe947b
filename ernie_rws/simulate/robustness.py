"""Robustness margins by bisection (issue item 5): the largest disturbance after which the robot still walks.

From a settled walk (the section snapshot of half step ``SETTLE_HALF_STEPS``, a left stance at
mid-stance), each trial applies one disturbance and must then walk ``SURVIVE_HALF_STEPS`` more half
steps without a fall:

- push: a horizontal impulse at the hip [N s], forwards (+) or backwards (-), at that mid-stance
  (a force impulse / ``run.PUSH_DURATION`` on x_h);
- step down / step up: the ground beyond half a step length ahead of the stance foot lowered or
  raised [m], so that the next touchdown lands on it, and the walk continues at the new height;
- torso mass error [kg]: the plant's torso heavier (+) or lighter (-) than the controller's model,
  for the whole walk from the plan's touchdown state (``SETTLE_HALF_STEPS`` + ``SURVIVE_HALF_STEPS``).

Bisection assumes survival is monotone in the magnitude over the bracket; ``ITERATIONS`` halvings
of the bracket give the margin to 1/2^ITERATIONS of it (the value reported is the largest survived).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import SimulationError
from ..result import GaitResult
from .model import SimOptions
from .run import Push, TerrainStep, Walker

SETTLE_HALF_STEPS = 10
SURVIVE_HALF_STEPS = 20
ITERATIONS = 4
BRACKETS = {"push_forward": 20.0, "push_backward": 20.0, "step_down": 0.04, "step_up": 0.04,
            "torso_mass_heavier": 8.0, "torso_mass_lighter": 8.0}  # [N s], [m], [kg]
UNITS = {"push_forward": "N s", "push_backward": "N s", "step_down": "m", "step_up": "m",
         "torso_mass_heavier": "kg", "torso_mass_lighter": "kg"}


@dataclass
class Margin:
    """The largest magnitude survived (in ``unit``), the bracket searched, and whether even the bracket's top survived.

    ``value`` 0 means that not even ``resolution`` survived."""

    name: str
    value: float
    bracket: float
    unit: str
    saturated: bool
    resolution: float = 0.0

    def text(self) -> str:
        if self.saturated:
            return f">= {self.value:.3g}"
        if self.value == 0.0:
            return f"< {self.resolution:.2g}"
        return f"{self.value:.3g}"


class _Trials:
    def __init__(self, gait: GaitResult, **walker_options):
        self.gait, self.options = gait, walker_options
        self.walker = Walker(gait, **walker_options)
        self.walker.reset_to_plan()
        log = self.walker.run(SETTLE_HALF_STEPS + 1, record=False, stop_at_section=SETTLE_HALF_STEPS)
        if log.stop_reason != "section":
            raise SimulationError(f"the undisturbed walk did not reach half step {SETTLE_HALF_STEPS}: {log.stop_reason}")
        self.section = log.mid_stance[-1]

    def survives(self, name: str, magnitude: float) -> bool:
        end = self.section.step + SURVIVE_HALF_STEPS + 1
        if name.startswith("torso_mass"):
            sign = 1.0 if name.endswith("heavier") else -1.0
            base = self.options.get("options") or SimOptions()
            opts = dict(self.options, options=replace(base, torso_mass_error=sign * magnitude))
            w = Walker(self.gait, **opts)
            w.reset_to_plan()
            return not w.run(SETTLE_HALF_STEPS + SURVIVE_HALF_STEPS, record=False).fell
        w = self.walker
        w.sim.set_terrain(1e3, 0.0)  # flat again
        w.restore(self.section)
        if name.startswith("push"):
            impulse = magnitude if name.endswith("forward") else -magnitude
            # the restored snapshot is already at the section: the push starts with the run
            log = w.run(end, record=False, pushes=(Push(impulse, -1),), start_push=True)
        else:
            height = magnitude if name == "step_up" else -magnitude
            log = w.run(end, record=False, terrain=(TerrainStep(height, -1),), start_terrain=True)
        w.sim.set_terrain(1e3, 0.0)
        return not log.fell


def robustness_margins(gait: GaitResult, names: tuple[str, ...] = tuple(BRACKETS), iterations: int = ITERATIONS,
                       **walker_options) -> dict[str, Margin]:
    """The margin of each disturbance in ``names`` (keys of ``BRACKETS``) for the closed loop walking ``gait``."""
    trials = _Trials(gait, **walker_options)
    out = {}
    for name in names:
        hi = BRACKETS[name]
        if trials.survives(name, hi):
            out[name] = Margin(name, hi, hi, UNITS[name], True, hi / 2**iterations)
            continue
        lo, top = 0.0, hi
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            if trials.survives(name, mid):
                lo = mid
            else:
                hi = mid
        out[name] = Margin(name, lo, top, UNITS[name], False, top / 2**iterations)
    return out

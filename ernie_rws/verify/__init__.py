"""Verify: independent checks of a gait that share no code with the NLP that produced it.

- :mod:`~ernie_rws.verify.recheck`: every constraint re-evaluated with numeric Pinocchio and numpy (:func:`check_gait`);
- :mod:`~ernie_rws.verify.integrate`: the plan's torques integrated forward with numeric Pinocchio and SciPy
  (:func:`integrate_gait`), how far they are from those that produce its motion (:func:`plan_inconsistency`), and
  how well a plan pins its stance foot (:func:`stance_pin`) and, where it has one, its double-support phase both
  feet (:func:`double_support_check`);
- :mod:`~ernie_rws.verify.touchdown`: the energy lost at touchdown and the work each rate rule books.
"""

from .integrate import (
    IntegrationCheck,
    double_support_check,
    integrate_gait,
    plan_inconsistency,
    single_support_points,
    stance_pin,
)
from .recheck import check_gait, clearance_between_points
from .touchdown import booked_work, interval_energy, touchdown_energy

__all__ = ["IntegrationCheck", "booked_work", "check_gait", "clearance_between_points", "double_support_check", "integrate_gait", "interval_energy",
           "plan_inconsistency", "single_support_points", "stance_pin", "touchdown_energy"]

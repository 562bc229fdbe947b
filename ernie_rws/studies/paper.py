"""The studies of the paper (Section III, Figs. 4-8), at full resolution or in a quick mode for CI."""

from __future__ import annotations

import numpy as np

from ..config import ProblemConfig
from ..robot import BODY_MASS, LEG_MASS
from .study import Case, Study

BASE_RATIO = BODY_MASS / LEG_MASS  # body-to-leg mass ratio of the base biped (2.72)
FIG6_SPEED = 0.18
WHEEL_MASSES = (1.0, 2.5, 5.0, 10.0)  # [kg] Fig. 8
REGENS = (0.0, 0.5, 1.0)  # eta_neg of the wheel motor, Fig. 5 and 7
SPEEDS = (0.10, 0.14, 0.18, 0.22, 0.26, 0.30)  # normalized speeds of the full Figs. 5 (all) and 8 (to 0.26)
# normalized step lengths of the full Fig. 7: every 0.1 from 0.2 (0.1 l = 0.072 m is below Table I's
# 0.1 m minimum step) to 1.3, and the paper's limit 1.25
STEPS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.25, 1.3)
LONG_STEP = 1.0  # normalized step length of the headline claim at long steps (the paper: more than 20 %)


QUICK_N = 30  # waypoints in quick mode (CI): the claims are then approximate; the full runs use N = 60


def _quick(quick: bool, kw: dict) -> dict:
    """Configuration overrides of a study: quick mode also halves the waypoints."""
    return {"N": QUICK_N, **kw} if quick else kw


def _grid(start: float, stop: float, num: int) -> tuple[float, ...]:
    return tuple(float(round(x, 6)) for x in np.linspace(start, stop, num))


def point_mass(mass: float = 10.0, **kw) -> ProblemConfig:
    """A point mass of ``mass`` [kg] at the hip (``kw``: further fields)."""
    return ProblemConfig(robot="point-mass", added_mass=mass, **kw)


def wheel(mass: float = 10.0, regen: float = 1.0, **kw) -> ProblemConfig:
    """A reaction wheel of ``mass`` [kg] whose motor regenerates ``regen`` (eta_neg) of its negative work."""
    return ProblemConfig(robot="wheel", added_mass=mass, eta_neg_wheel=regen, **kw)


def case_label(config: ProblemConfig, regeneration: bool = True) -> str:
    """The label of a point-mass or wheel case: ``10 kg point mass``, ``10 kg RWS, 50 % regeneration``
    (``regeneration=False``: ``10 kg RWS``); the one home of these names."""
    if not config.has_wheel:
        return f"{config.added_mass:g} kg point mass"
    return f"{config.added_mass:g} kg RWS" + (f", {int(100 * config.eta_neg_wheel)} % regeneration" if regeneration else "")


def baseline_and_wheels(speed_free: bool, **kw) -> tuple[Case, ...]:
    """The 10 kg point mass and the 10 kg wheels at every eta_neg of :data:`REGENS` measured against it."""
    free = {"speed": None} if speed_free else {}
    base = point_mass(10.0, **free, **kw)
    wheels = [wheel(10.0, r, **free, **kw) for r in REGENS]
    return (Case(case_label(base), base),) + tuple(Case(case_label(w), w, case_label(base)) for w in wheels)


def fig4(quick: bool = False, **kw) -> Study:
    """c_et at the optimal speed and step length over the body-to-leg mass ratio, 4 constraint sets."""
    # full: the base biped, +5 kg, +10 kg (4.72), +16.4 kg (6.0)
    values = _grid(BASE_RATIO, 5.2, 2) if quick else (BASE_RATIO, 18.6 / LEG_MASS, 23.6 / LEG_MASS, 6.0)
    kw = _quick(quick, kw)
    sets = (("clearance, K_flex 15 deg", True, 15.0), ("clearance, K_flex 10 deg", True, 10.0),
            ("clearance, K_flex 0 deg", True, 0.0), ("no clearance, K_flex 0 deg", False, 0.0))
    cases = tuple(Case(label, point_mass(0.0, speed=None, clearance=clr, knee_flex=kf, **kw)) for label, clr, kf in sets)
    return Study("fig4", "mass-ratio", values, cases, "Minimum walking cost of the base biped over the body-to-leg mass ratio")


def fig5(quick: bool = False, **kw) -> Study:
    """% reduction of c_et by a 10 kg wheel (eta_neg 0, 0.5, 1) against a 10 kg point mass, over speed."""
    values = (0.14, FIG6_SPEED, 0.24) if quick else SPEEDS
    cases = baseline_and_wheels(False, **_quick(quick, kw))
    return Study("fig5", "speed", values, cases, "c_et reduction by a 10 kg reaction wheel over normalized speed")


def fig7(quick: bool = False, **kw) -> Study:
    """c_et over normalized step length 0.1-1.3 (speed free): point mass and the three wheels."""
    values = (0.4, 1.0, 1.25) if quick else STEPS  # quick: 1.0 for the long-step claim, 1.25 the paper's limit
    cases = baseline_and_wheels(True, **_quick(quick, kw))
    return Study("fig7", "step-length", values, cases, "c_et over normalized step length")


def fig8(quick: bool = False, **kw) -> Study:
    """% reduction of c_et by wheels of 1, 2.5, 5 and 10 kg (eta_neg = 1) against equal point masses."""
    values = (FIG6_SPEED, 0.24) if quick else SPEEDS[:-1]
    kw = _quick(quick, kw)
    masses = (1.0, 10.0) if quick else WHEEL_MASSES
    cases = []
    for m in masses:
        base, rws = point_mass(m, **kw), wheel(m, 1.0, **kw)
        cases += [Case(case_label(base), base), Case(case_label(rws, regeneration=False), rws, case_label(base))]
    return Study("fig8", "speed", values, tuple(cases), "c_et reduction over normalized speed for four wheel masses")


def optimal_speed(quick: bool = False, **kw) -> Study:
    """The optimal gait (speed and step length free) of the point mass and the three 10 kg wheels."""
    cases = baseline_and_wheels(True, **_quick(quick, kw))
    return Study("optimal", "wheel-mass", (10.0,), cases, "Optimal gaits, speed and step length free")


def paper_studies(quick: bool = False, **kw) -> list[Study]:
    """Every study of the reproduction; ``kw`` overrides configuration fields (sensitivity)."""
    return [optimal_speed(quick, **kw), fig4(quick, **kw), fig5(quick, **kw), fig7(quick, **kw), fig8(quick, **kw)]

"""The reference past the plan's phase range and the ground-aware swing (issue 18): fast, on the committed
optimal-speed gaits of tests/data/gaits (no solve, no walk)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.model import build_model
from ernie_rws.result import load_gait
from ernie_rws.simulate.controller import ControllerGains, WalkingController
from ernie_rws.simulate.reference import KNEE_FLOOR, build_reference

GAITS = Path(__file__).resolve().parent / "data" / "gaits"
NAMES = ("point_mass_10kg_optimal", "point_mass_10kg_optimal_hybrid", "wheel_10kg_optimal", "wheel_10kg_optimal_hybrid")


def _setup(name: str, **gains):
    gait = load_gait(GAITS / f"{name}.npz")
    robot = build_model(gait.urdf)
    ref = build_reference(gait, robot)
    limits = np.full(robot.nu, 40.0)
    return ref, WalkingController(robot, ref, limits, ControllerGains(**gains), "plan" if robot.has_wheel else "phase")


@pytest.mark.parametrize("name", NAMES)
def test_reference_past_the_plan_is_continuous_and_within_the_knee_stops(name):
    """Past theta_N (a late touchdown) the "continue" reference joins the plan with its value and slope (C1),
    stays bounded, and keeps both knees KNEE_FLOOR from their stop up to s = 1.5. The earlier end-tangent
    extrapolation ("linear") commands a knee beyond its stop there, on every one of these gaits."""
    ref, _ = _setup(name)
    th1, span = ref.theta_end, ref.theta_end - ref.theta_start
    y0, dy0, _ = ref.outputs(th1)
    y, dy, _ = ref.desired(th1 + 1e-7, "continue")
    assert np.allclose(y, y0, atol=1e-5) and np.allclose(dy, dy0, rtol=1e-3, atol=1e-3)
    past = np.array([ref.desired(th1 + k * span / 200, "continue")[0] for k in range(1, 101)])
    assert np.all(past[:, [1, 3]] >= KNEE_FLOOR - 1e-9), past[:, [1, 3]].min(axis=0)
    assert np.all(np.abs(np.diff(past, axis=0)) < 0.05)  # no jump between samples 0.5 % of the phase range apart
    assert np.all(np.abs(past - y0) < 0.5)  # bounded: within 0.5 rad of the touchdown posture
    linear = np.array([ref.desired(th1 + k * span / 200, "linear")[0] for k in range(1, 101)])
    assert linear[:, [1, 3]].min() < 0.0  # the old extrapolation: a knee past its stop within s <= 1.5


@pytest.mark.parametrize("name", NAMES)
def test_sensed_swing_clears_a_raised_step_of_10_mm(name):
    """With the next foothold 10 mm up from half a step length ahead (known at mid-stance), the swing foot's
    reference is at least 10 mm up wherever it is beyond the edge (less the foot's radius), and lands at
    10 mm at the end of the plan; the blind reference is on the old ground there (a scuff)."""
    ref, c = _setup(name)
    _, blind = _setup(name, swing="blind")
    edge, rise = 0.5 * ref.step_length, 0.010
    c.set_terrain(0.0, 0.0, rise, edge, 0.5)
    blind.set_terrain(0.0, 0.0, rise, edge, 0.5)
    assert blind.terrain is None and c.terrain is not None
    radius = 0.005
    for s in np.linspace(0.5, 1.0, 201):
        th = ref.theta_start + s * (ref.theta_end - ref.theta_start)
        x, z = c._swing_foot(th, c.base(th)[0])
        zp = c._swing_foot(th, blind.base(th)[0])[1]
        if x >= edge - radius:
            assert z >= rise - 1e-4, (s, x, z)
        assert z >= zp - 1e-9  # never below the plan's path
    z_end = c._swing_foot(ref.theta_end, c.base(ref.theta_end)[0])[1]
    z_plan = c._swing_foot(ref.theta_end, blind.base(ref.theta_end)[0])[1]
    assert z_end == pytest.approx(z_plan + rise, abs=2e-4) and z_plan < rise / 2


def test_sensed_swing_is_smooth_where_the_ground_becomes_known():
    """The shift fades in from the phase at which the ground became known: no jump of the reference there."""
    ref, c = _setup("point_mass_10kg_optimal_hybrid")
    th = ref.theta_start + 0.5 * (ref.theta_end - ref.theta_start)
    before = c.base(th)[0]
    c.set_terrain(0.0, 0.0, 0.02, 0.5 * ref.step_length, 0.5)
    assert np.allclose(c.base(th)[0], before, atol=1e-9)


def test_unknown_beyond_or_swing_mode_is_refused():
    with pytest.raises(ConfigError, match="ControllerGains.beyond"):
        _setup("point_mass_10kg_optimal", beyond="hold")
    with pytest.raises(ConfigError, match="ControllerGains.swing"):
        _setup("point_mass_10kg_optimal", swing="radar")

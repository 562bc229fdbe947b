"""The counterfactual knobs of the Walker (issue 18, what limits the robustness targets): the torque limits
scaled in the plant and the controller alike, and the slip fall criterion. Fast, on a committed gait."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.result import load_gait
from ernie_rws.simulate.run import FALL_SLIP, Walker

GAIT = Path(__file__).resolve().parent / "data" / "gaits" / "point_mass_10kg_optimal_hybrid.npz"


@pytest.fixture(scope="module")
def gait():
    return load_gait(GAIT)


def test_torque_scale_raises_the_plant_and_controller_limits(gait):
    """torque_scale = 2 doubles the controller's clip and MuJoCo's ctrlrange; the default leaves the plant's
    ctrlrange at the URDF's efforts and the controller at min(Table I, URDF)."""
    w1, w2 = Walker(gait), Walker(gait, torque_scale=2.0)
    assert np.allclose(w2.limits, 2.0 * w1.limits) and np.all(w1.limits > 0)
    assert np.allclose(w2.controller.limits, w2.limits)
    ctrl = w2.sim.model.actuator_ctrlrange[w2.sim.actuator_index]
    assert np.allclose(ctrl[:, 1], w2.limits) and np.allclose(ctrl[:, 0], -w2.limits)
    assert np.allclose(w1.sim.model.actuator_ctrlrange[w1.sim.actuator_index][:, 1], w1.sim.limits)
    # the plant really gives the raised torque: MuJoCo clamps ctrl to ctrlrange in the actuator force
    w2.reset_to_plan()
    w2.data.ctrl[w2.sim.actuator_index] = 1.9 * w1.limits
    import mujoco
    mujoco.mj_forward(w2.sim.model, w2.data)
    assert np.allclose(w2.data.actuator_force[w2.sim.actuator_index], 1.9 * w1.limits)


def test_torque_scale_by_actuator_name(gait):
    """A dict scales the named motors only; an unknown name is refused."""
    w1, w2 = Walker(gait), Walker(gait, torque_scale={"left_knee": 2.0})
    names = list(w1.robot.actuator_names)
    k = names.index("left_knee")
    assert w2.limits[k] == pytest.approx(2.0 * w1.limits[k])
    others = [i for i in range(len(names)) if i != k]
    assert np.allclose(w2.limits[others], w1.limits[others])
    assert w2.sim.model.actuator_ctrlrange[w2.sim.actuator_index][k, 1] == pytest.approx(2.0 * w1.limits[k])
    with pytest.raises(ConfigError):
        Walker(gait, torque_scale={"wheel": 2.0})  # the point-mass robot has no wheel


def test_fall_slip_is_the_slip_criterion(gait):
    """The same undisturbed walk of two half steps: no fall at the default 5 mm, a slip fall at 1 micrometre
    (the stance foot creeps by more than that under load)."""
    assert Walker(gait).fall_slip == FALL_SLIP
    w = Walker(gait)
    w.reset_to_plan()
    assert not w.run(2, record=False).fell
    w = Walker(gait, fall_slip=1e-6)
    w.reset_to_plan()
    log = w.run(2, record=False)
    assert log.fell and log.fall_mode == "slip"


@pytest.mark.parametrize("kw", [{"torque_scale": 0.0}, {"torque_scale": -1.0}, {"torque_scale": {"left_hip": 0.0}},
                                {"fall_slip": 0.0}])
def test_bad_knobs_are_refused(gait, kw):
    with pytest.raises(ConfigError):
        Walker(gait, **kw)

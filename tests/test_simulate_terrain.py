"""The simulation's ground: MuJoCo collides with a raised or lowered step where it is laid (fast tier)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.model import build_model
from ernie_rws.simulate.plant import Ground, SimOptions, add_ground, build_mujoco

BALL = 0.05  # [m] radius of the test ball


def _ball_on_ground(height: float, edge: float = -0.5, steps: int = 1500) -> float:
    """A 5 cm ball dropped from 0.3 m over the ground laid ``height`` [m] beyond ``edge``: its resting centre z [m]
    above the surface a foot point would rest on (the surface itself is one foot radius lower)."""
    options = SimOptions()
    spec = mujoco.MjSpec()
    spec.option.timestep = 1e-3
    add_ground(spec, options)
    ball = spec.worldbody.add_body(name="ball", pos=[0.0, 0.0, 0.3])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL, 0, 0], mass=1.0, contype=2, conaffinity=1)
    model = spec.compile()
    data = mujoco.MjData(model)
    ground = Ground.of(model, options.foot_radius)
    ground.reset(data)
    ground.set_ahead(edge, height, data)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return float(data.qpos[2]) + options.foot_radius


@pytest.mark.parametrize("height", [0.03, 0.001, -0.02])
def test_ball_rests_on_the_step_at_its_height(height):
    """A ball dropped beyond the edge comes to rest on the step's surface (its centre one radius above the step's
    height, within 1 mm), whether the step is raised 30 mm or 1 mm or lowered 20 mm: the ground is collided with
    where it is laid, not where it was compiled."""
    z = _ball_on_ground(height)
    assert z == pytest.approx(height + BALL, abs=1e-3)


def test_ball_before_the_edge_rests_on_the_old_ground():
    """The ground before the edge stays at z = 0 when the ground beyond it is raised."""
    assert _ball_on_ground(0.03, edge=0.5) == pytest.approx(BALL, abs=1e-3)


def test_feet_land_on_a_raised_step():
    """The robot, legs straight and 1 cm above a 20 mm step, falls onto it: both feet stop at the step's height
    (within 1 mm, the soft contact's penetration) and touch the step's tile, not the floor plane below it."""
    robot = build_model(kind="point-mass", mass=10.0)
    sim = build_mujoco(robot)
    height = 0.02
    q, v = np.zeros(robot.nv), np.zeros(robot.nv)
    q[robot.index("z_h")] = 0.72 + height + 0.01
    q[robot.index("left_knee")] = q[robot.index("right_knee")] = 0.05  # just off the hardstop
    sim.reset_ground()
    sim.set_ground_ahead(-0.3, height)
    sim.set_state(q, v)
    touched = set()
    for _ in range(int(0.08 / sim.model.opt.timestep)):  # 80 ms: the 1 cm drop and the impact
        mujoco.mj_step(sim.model, sim.data)
        for c in sim.data.contact[: sim.data.ncon]:
            touched |= {int(c.geom1), int(c.geom2)} & set(sim.ground.geoms)
    feet_z = sim.foot_positions()[:, 1]
    np.testing.assert_allclose(feet_z, height, atol=1e-3)
    assert touched == {sim.ground.geoms[2]}, touched  # the tile beyond the edge, and neither the plane nor the other tile


def test_ground_height_at_either_side_of_the_edge():
    """``ground_at`` reports 0 before the edge and the step's height beyond it (what the fall criteria measure against)."""
    sim = build_mujoco(build_model(kind="base"))
    sim.reset_ground()
    assert sim.ground_at(1.0) == pytest.approx(0.0, abs=1e-12)
    sim.set_ground_ahead(0.2, -0.015)
    assert sim.ground_at(0.1) == pytest.approx(0.0, abs=1e-12)
    assert sim.ground_at(0.3) == pytest.approx(-0.015, abs=1e-12)
    sim.set_ground_ahead(0.6, 0.01)  # the next foothold: the ground between the edges keeps its height
    assert sim.ground_at(0.4) == pytest.approx(-0.015, abs=1e-12)
    assert sim.ground_at(0.7) == pytest.approx(0.01, abs=1e-12)


def test_bad_ground_height_is_refused():
    """A ground height of 2 m is refused with the field named."""
    sim = build_mujoco(build_model(kind="base"))
    with pytest.raises(ConfigError, match="ground height"):
        sim.set_ground_ahead(0.2, 2.0)

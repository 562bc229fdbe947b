"""The NLP's structure: every constraint group present, bounds from Table I, periodicity as specified."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import build_model
from ernie_rws.robot import robot_description
from ernie_rws.transcription import CONTACT_NAMES, build_transcription, clearance
from ernie_rws.transcription.base import H_SCALE, U_SCALE

GROUPS = {"dynamics_position", "dynamics_momentum", "friction_cone", "min_normal_force", "foot_height", "swing_clearance",
          "complementarity_height", "complementarity_knee", "complementarity_slip", "thigh_angle", "shank_angle",
          "periodicity", "step_length", "energy_split"}


def _build(**kw):
    cfg = ProblemConfig(N=10, **kw)
    robot = build_model(robot_description(cfg.robot, cfg.added_mass, cfg.wheel_radius))
    return cfg, robot, build_transcription(cfg, robot, build_dynamics(robot))


@pytest.mark.parametrize("robot", ["base", "point-mass", "wheel"])
def test_every_constraint_group_is_present(robot):
    """Eqs. (3)-(11), the absolute-angle bounds, periodicity and the fixed speed are all in the NLP."""
    _, _, tr = _build(robot=robot)
    names = {g.name for g in tr.groups}
    assert GROUPS | {"speed"} == names


def test_group_sizes_match_the_formulation():
    """N-1 backward-Euler steps; cone, height and complementarity at waypoints 2..N (waypoint 1 repeats N); periodicity without x_h and wheel angle."""
    cfg, robot, tr = _build(robot="wheel")
    N, nv, nu = cfg.N, robot.nv, robot.nu
    size = {g.name: g.stop - g.start for g in tr.groups}
    assert size["dynamics_position"] == size["dynamics_momentum"] == (N - 1) * nv
    assert size["friction_cone"] == 4 * (N - 1) and size["min_normal_force"] == N - 1  # waypoint 1 repeats N
    assert size["complementarity_height"] == 2 * (N - 1) and size["complementarity_knee"] == 2 * (N - 1)
    assert size["complementarity_slip"] == 2 * 2 * 2 * (N - 1)  # two feet, two components, two sides
    assert size["periodicity"] == (nv - 2) + nv + nu + len(CONTACT_NAMES)
    # the exact split: one slack constraint per limb motor (eta_neg 0 < eta_pos) and interval; the
    # wheel at eta_neg = eta_pos = 1 needs none
    assert tr.layout.slack_motors == (0, 1, 2, 3)
    assert size["energy_split"] == (N - 1) * 4


def test_the_blend_has_no_slack_and_the_split_one_per_regenerating_motor():
    """energy="blend" adds no variables; with the split every motor whose eta_neg < eta_pos gets a slack."""
    _, _, blend = _build(robot="wheel", energy="blend")
    assert blend.layout.ns == 0 and "energy_split" not in {g.name for g in blend.groups}
    _, _, half = _build(robot="wheel", eta_neg_wheel=0.5)
    assert half.layout.slack_motors == (0, 1, 2, 3, 4)


def test_bounds_follow_table_one():
    """Hip height, pitch, knee flexion, joint and wheel rates, torques and h carry Table I's limits."""
    cfg, robot, tr = _build(robot="wheel", knee_flex=15.0)
    block = tr.block
    lb = tr.lbx[:-1].reshape(cfg.N, block)
    ub = tr.ubx[:-1].reshape(cfg.N, block)
    nv = robot.nv
    i = robot.index
    assert np.all(lb[:, i("z_h")] == 0.43) and np.all(ub[:, i("z_h")] == 0.72)
    assert np.all(ub[:, i("pitch")] == 0.1)
    assert np.all(lb[:, i("left_knee")] == pytest.approx(math.radians(15.0)))
    assert np.all(ub[:, nv + i("left_hip")] == pytest.approx(120 * 2 * math.pi / 60))
    assert np.all(ub[:, nv + i("wheel")] == pytest.approx(240 * 2 * math.pi / 60))
    u = slice(2 * nv, 2 * nv + robot.nu)
    assert np.allclose(ub[:, u] * U_SCALE, [40, 40, 40, 40, 20])
    assert tr.lbx[-1] * H_SCALE == pytest.approx(0.005) and tr.ubx[-1] * H_SCALE == pytest.approx(0.05)
    assert np.all(lb[:, 2 * nv + robot.nu + CONTACT_NAMES.index("left_foot_z")] == 0.0)


def test_clearance_parabola_is_clipped_and_scaled():
    """c(s) = min(C_max, k 4 C_max s (1 - s)): zero at both ends, C_max over the middle for k = 2."""
    s = np.linspace(0, 1, 101)
    c = clearance(s, 0.1, 2.0)
    assert c[0] == 0.0 and c[-1] == 0.0 and c.max() == pytest.approx(0.1)
    assert np.all(c[40:61] == 0.1)
    assert clearance(np.array([0.25]), 0.1, 1.0)[0] == pytest.approx(0.075)


def test_swing_clearance_bounds_follow_the_switch():
    """With clearance off the swing foot only has to stay above the ground."""
    _, _, on = _build(robot="base")
    _, _, off = _build(robot="base", clearance=False)
    g_on = next(g for g in on.groups if g.name == "swing_clearance")
    g_off = next(g for g in off.groups if g.name == "swing_clearance")
    assert on.lbg[g_on.start : g_on.stop].max() == pytest.approx(0.1)
    assert np.all(off.lbg[g_off.start : g_off.stop] == 0.0)


@pytest.mark.parametrize("form", ["contact-implicit", "hybrid"])
@pytest.mark.parametrize("robot", ["base", "wheel"])
def test_a_transcription_restored_without_its_graph_evaluates_like_the_built_one(robot, form):
    """What a solve on a cached library needs (bounds, groups, layout, unpacking, the numeric functions, the
    violations) survives numeric_state -> from_numeric_state; the graph does not."""
    import io

    from ernie_rws.solve import hybrid_config
    from ernie_rws.transcription.hybrid import build_hybrid_transcription

    cfg = ProblemConfig(N=10, robot=robot, speed=0.2)
    if form == "hybrid":
        cfg = hybrid_config(cfg, 6)
    model = build_model(robot_description(cfg.robot, cfg.added_mass, cfg.wheel_radius))
    tr = (build_transcription if form == "contact-implicit" else build_hybrid_transcription)(cfg, model, build_dynamics(model))
    buffer = io.BytesIO()
    np.savez(buffer, **tr.numeric_state())  # as the solver keeps it in the cache
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as state:
        back = type(tr).from_numeric_state(cfg, model, state, tr.functions["g"])
    assert back.nlp is None and back.dyn is None and back.mode == tr.mode == "speed"
    assert back.layout == tr.layout and back.groups == tr.groups and set(back.functions) == set(tr.functions)
    for name in ("lbx", "ubx", "lbg", "ubg"):
        np.testing.assert_array_equal(getattr(back, name), getattr(tr, name))
    rng = np.random.default_rng(3)
    x = rng.uniform(0.1, 1.0, len(tr.lbx))
    p = tr.parameters(1e-3) if form == "contact-implicit" else tr.parameters()
    for name in tr.NUMERIC_FUNCTIONS:
        assert float(back.functions[name](x, p)) == float(tr.functions[name](x, p))
    assert back.violations(x, p) == tr.violations(x, p)
    z = tr.unpack(x)
    for k, value in back.unpack(x).items():
        np.testing.assert_array_equal(value, z[k])
    if form == "contact-implicit":
        np.testing.assert_array_equal(back.pack(z["q"], z["v"], z["u"], z["lam"], z["h"]),
                                      tr.pack(z["q"], z["v"], z["u"], z["lam"], z["h"]))
        np.testing.assert_array_equal(back.project(x), tr.project(x))

"""The contact-consistent laws of the walking controller (issue 18): a commanded foot force a unilateral
contact with friction can give, and a landing foot kept at its touchdown point."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.result import load_gait
from ernie_rws.simulate.controller import ControllerGains

GAITS = Path(__file__).resolve().parent / "data" / "gaits"


@pytest.fixture(scope="module")
def walker_pair():
    """The committed 10 kg point-mass optimum (contact-implicit, optimal speed) under the pinned and the cone law."""
    from ernie_rws.simulate.run import Walker

    gait = load_gait(GAITS / "point_mass_10kg_optimal.npz")
    return gait, Walker(gait, gains=ControllerGains(contact="pinned")), Walker(gait, gains=ControllerGains(contact="cone"))


def _plan_states(gait, walker, rng, count):
    order = [gait.coordinate_names.index(n) for n in walker.robot.coordinate_names]
    for _ in range(count):
        k = int(rng.integers(1, gait.q.shape[0]))
        q, v = gait.q[k, order].copy(), gait.v[k, order].copy()
        v += rng.normal(0.0, 0.5, v.shape)  # [m/s, rad/s] a disturbed state about the plan
        yield q, v


def test_cone_law_commands_a_force_the_contact_can_give(walker_pair):
    """At 40 seeded disturbed plan states, wherever the pinned-foot torques need a foot force outside the
    friction cone (or pulling on the ground), the cone law's torques are within their limits and need a force
    with lam_z >= normal_min and |lam_x| <= cone_mu lam_z (to 1e-6 N); elsewhere both laws give the same torques."""
    gait, pinned, cone = walker_pair
    g = cone.controller.gains
    rng = np.random.default_rng(7)
    outside = 0
    for q, v in _plan_states(gait, pinned, rng, 40):
        u_p, _, _ = pinned.controller.compute(q, v)
        lam_p = pinned.controller.foot_force
        u_c, _, _ = cone.controller.compute(q, v)
        lam_c = cone.controller.foot_force
        if lam_p[1] >= g.normal_min and abs(lam_p[0]) <= g.cone_mu * lam_p[1] and np.all(np.abs(u_p) < pinned.limits):
            np.testing.assert_allclose(u_c, u_p, atol=1e-9)
            continue
        outside += 1
        assert np.all(np.abs(u_c) <= cone.limits + 1e-9)
        assert lam_c[1] >= g.normal_min - 1e-6
        assert abs(lam_c[0]) <= g.cone_mu * lam_c[1] + 1e-6
    assert outside >= 5  # the disturbances do take the pinned law outside the cone


def test_unknown_contact_law_is_refused_naming_the_field(walker_pair):
    """A contact law outside CONTACT_LAWS is refused with the field's name."""
    from ernie_rws.simulate.controller import WalkingController

    _, pinned, _ = walker_pair
    with pytest.raises(ConfigError, match="ControllerGains.contact"):
        WalkingController(pinned.robot, pinned.ref, pinned.limits, ControllerGains(contact="rigid"))


@pytest.mark.slow
def test_landing_law_keeps_the_landing_foot_on_a_10mm_step_up():
    """Walking onto a 10 mm step up from the settled walk of the point-mass optimum, the pinned-foot law lets the
    landing foot skid over 5 mm in the first 50 ms after the touchdown (measured 6.6 mm) and the landing law
    keeps it under 1 mm. With the swing path and reference of that measurement (``swing="blind"``,
    ``beyond="linear"``): the sensed swing, the default now, lands the foot on the step differently."""
    from ernie_rws.simulate.robustness import Case, SweepPlan, Trial, landing_excursion

    gait = load_gait(GAITS / "point_mass_10kg_optimal.npz")
    slips = {}
    for law in ("pinned", "landing"):
        case = Case("pm", gait, "point_mass", SweepPlan(settle=10, survive=1), extra={"gains": ControllerGains(contact=law, beyond="linear", swing="blind")})
        case.settled()
        _, slips[law], _ = landing_excursion(case, Trial("step_up", 0.01))
    assert slips["pinned"] > 5e-3, slips
    assert slips["landing"] < 1e-3, slips

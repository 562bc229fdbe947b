"""The touchdown's energy and the work each rate rule books, recomputed from a gait with numeric Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.solve import refine_gait
from ernie_rws.verify import booked_work, touchdown_energy

from conftest import solved


@pytest.fixture(scope="module")
def hybrid():
    return refine_gait(solved("point_mass", 20), 10)


def test_a_plastic_impact_loses_exactly_the_kinetic_energy_of_the_velocity_jump(hybrid):
    """For the hybrid gait's rigid, perfectly plastic touchdown (M (v+ - v-) = J' Lambda, J v+ = 0) the kinetic energy
    before minus after equals 1/2 (v- - v+)' M (v- - v+) > 0 (to 1e-9 relative): nothing is gained at an impact."""
    e = touchdown_energy(hybrid)
    assert e["lost"] > 0.0
    assert e["before"] - e["after"] == pytest.approx(e["lost"], rel=1e-9)
    assert e["motor_work"] == 0.0


def test_a_velocity_jump_that_is_no_plastic_impact_breaks_the_identity(hybrid):
    """The identity is not vacuous: with v+ scaled by 1.1 (no longer the impact's) before - after and the jump's
    energy differ by more than 1 %."""
    import dataclasses

    wrong = dataclasses.replace(hybrid, impact={**hybrid.impact, "v_plus": 1.1 * np.asarray(hybrid.impact["v_plus"])})
    e = touchdown_energy(wrong)
    assert abs(e["before"] - e["after"] - e["lost"]) > 0.01 * e["lost"]


def test_the_positive_work_under_each_rule_is_what_the_energy_model_books_beyond_the_copper_losses():
    """On the contact-implicit point-mass optimum (N = 20; limb motors with eta_pos 1, eta_neg 0) E under each rate rule
    minus the resistive term h sum R u^2 is the motors' positive work under that rule (to 1e-9 J); under w_i = v_i it is
    the work the backward-Euler dynamics do, and the two rules differ."""
    from ernie_rws.model import model_of
    from ernie_rws.transcription.energy import motor_constants

    ci = solved("point_mass", 20)
    w = booked_work(ci)
    resistive = ci.h * float((motor_constants(ci.config, model_of(ci.config)).resistive * ci.u[1:] ** 2).sum())
    assert ci.energy_by_rule["backward-euler"] - resistive == pytest.approx(w["dynamics_positive"], abs=1e-9)
    assert ci.energy_by_rule["trapezoid"] - resistive == pytest.approx(w["trapezoid_positive"], abs=1e-9)
    assert abs(w["dynamics_positive"] - w["trapezoid_positive"]) > 1e-3


def test_the_motors_net_work_over_a_hybrid_phase_is_what_the_impact_loses(hybrid):
    """Periodic motion with the stance foot pinned: the motors' net work along the collocation polynomials (Simpson's
    rule over each interval of T / N) equals the rigid impact's loss (to 2 % of it: quadrature and the pin between the
    points); with the points' spacing taken for the interval it would be half of it."""
    assert booked_work(hybrid)["dynamics_net"] == pytest.approx(touchdown_energy(hybrid)["lost"], rel=0.02)

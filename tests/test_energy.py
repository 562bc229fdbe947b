"""The energy model, eqs. (12)-(14): the eta blend, and the energy of saved gaits."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.transcription.energy import eta_blend, eta_sharp, gait_energy, motor_power


@pytest.mark.parametrize("eta_neg", [0.0, 0.5, 1.0])
def test_eta_blend_equals_eta_outside_its_band(eta_neg):
    """eq. (13): eta is eta_pos above +delta and eta_neg below -delta."""
    delta = 0.05
    p = np.concatenate([np.linspace(-50, -delta, 50), np.linspace(delta, 50, 50)])
    assert np.array_equal(eta_blend(p, 1.0, eta_neg, delta), eta_sharp(p, 1.0, eta_neg))


def test_eta_blend_is_C1():
    """The blend and its derivative are continuous at both ends of the band (the cubic is C1)."""
    delta, e = 0.5, 1e-7
    f = lambda p: eta_blend(np.asarray(p), 1.2, 0.3, delta)  # noqa: E731
    d = lambda p: (f(p + e) - f(p - e)) / (2 * e)  # noqa: E731
    for edge in (-delta, delta):
        assert f(edge - e) == pytest.approx(f(edge + e), abs=1e-6)
        assert d(edge - 10 * e) == pytest.approx(0.0, abs=1e-4)
        assert d(edge + 10 * e) == pytest.approx(0.0, abs=1e-4)
    inside = np.linspace(-delta, delta, 101)
    assert np.all(np.diff(f(inside)) >= 0)  # monotone from eta_neg to eta_pos


def test_eta_blend_symbolic_equals_numeric():
    """The CasADi evaluation (used in the NLP) equals the numpy one."""
    import casadi as ca

    x = ca.SX.sym("x")
    fn = ca.Function("f", [x], [eta_blend(x, 1.0, 0.5, 0.1)])
    for p in (-1.0, -0.05, 0.0, 0.02, 0.3):
        assert float(fn(p)) == pytest.approx(float(eta_blend(np.array(p), 1.0, 0.5, 0.1)), abs=1e-14)


def test_zero_torque_gait_costs_zero():
    """With u = 0 at every waypoint the electrical energy is exactly zero, whatever the motion."""
    rng = np.random.default_rng(1)
    v = rng.normal(size=(60, 8))
    B = np.eye(8)[:, 3:]
    E, per_motor = gait_energy(np.zeros((60, 5)), v, 0.015, B, 319.0 / 91**2, 1.0, 0.0)
    assert E == 0.0 and np.all(per_motor == 0.0)


def test_resistive_and_mechanical_terms():
    """eq. (12): P = R_a/(k_t N_r)^2 u^2 + eta u w, regenerated work returned at eta_neg."""
    rho = 319.0 / 91.0**2
    assert motor_power(10.0, 2.0, rho, 1.0, 0.0, None) == pytest.approx(rho * 100 + 20.0)
    assert motor_power(10.0, -2.0, rho, 1.0, 0.0, None) == pytest.approx(rho * 100)
    assert motor_power(10.0, -2.0, rho, 1.0, 1.0, None) == pytest.approx(rho * 100 - 20.0)


def test_energy_of_saved_gait_equals_reported(wheel_gait_file):
    """E recomputed from the saved trajectories (sharp eta) equals the reported E and c_et."""
    from ernie_rws.model import GRAVITY, build_model
    from ernie_rws.result import load_gait
    from ernie_rws.robot import load_description

    r = load_gait(wheel_gait_file)
    robot = build_model(load_description(r.urdf))
    cfg = r.config
    eta_neg = np.array([cfg.eta_neg_wheel if n == "wheel" else cfg.eta_neg_limbs for n in r.actuator_names])
    # written out independently of gait_energy: eq. (14) with the trapezoid rates
    w = 0.5 * (r.v[:-1] + r.v[1:]) @ robot.B
    u = r.u[1:]
    mech = u * w
    P = cfg.ra_over_kt2 / robot.reductions**2 * u**2 + np.where(mech > 0, cfg.eta_pos, eta_neg) * mech
    E = r.h * P.sum()
    assert E == pytest.approx(r.energy, rel=1e-12)
    assert r.h * P.sum(axis=0) == pytest.approx(r.energy_per_motor, rel=1e-10, abs=1e-12)
    assert r.cost_of_transport == pytest.approx(E / (r.total_mass * GRAVITY * r.step_length), rel=1e-12)
    # the smoothed value the optimiser saw differs from the sharp one by less than 0.5 %
    assert r.cost_of_transport_smooth == pytest.approx(r.cost_of_transport, rel=5e-3)

"""Parametric sensitivities (issue 20, item 6): d c_et / d (wheel mass, wheel gear ratio, R_a / k_t^2)
from the NLP's multipliers, checked against central differences of re-solved optima (N = 20)."""

from __future__ import annotations

import json

import pytest

from ernie_rws.cli import main
from ernie_rws.errors import ConfigError
from ernie_rws.model import GRAVITY
from ernie_rws.solve import build_solver, solve_gait
from ernie_rws.studies.design.parametric import (
    ALL_PARAMETERS,
    FD_STEP,
    PARAMETERS,
    WHEEL_MOTOR_RATIO,
    WHEEL_RADIUS,
    finite_difference,
    parametric_sensitivities,
    wheel_resistive_energy,
)
from ernie_rws.transcription.energy import motor_constants

from problems import case

# Relative agreement of the multipliers' derivative with the central difference at FD_STEP. Measured
# (N = 20, the 10 kg wheel at v* 0.18, eta_neg 1): 8e-9 (mass), 8e-8 (gear ratio), 2e-8 (R_a / k_t^2),
# and 1e-5 to 1e-6 at a 10x larger step (the O(step^2) truncation). 1e-5 sits 100x above the measured
# error and far below the smallest error of a wrong derivative: the mass's weight term -c_et / m alone is
# 16 % of d c_et / d m_w, a missed objective scale a factor of 10, a wrong multiplier sign 100 % and more.
FD_RTOL = 1e-5


def test_each_sensitivity_matches_a_central_difference_of_re_solved_optima(wheel_gait):
    sens = parametric_sensitivities(wheel_gait)
    assert tuple(sens) == PARAMETERS
    for name, s in sens.items():
        fd = finite_difference(wheel_gait, name, compiled=False)  # the virtual machine: no compilation in the fast tier
        assert fd.statuses == ("Solve_Succeeded", "Solve_Succeeded"), (name, fd)
        assert fd.step == pytest.approx(FD_STEP * s.value)
        assert fd.derivative == pytest.approx(s.derivative, rel=FD_RTOL), name


def test_objective_only_parameters_are_the_resistive_energy_and_the_mass_takes_the_dynamics(wheel_gait):
    """R_a / k_t^2 enters the objective alone: its multiplier derivative is E_resistive / (R_a/k_t^2 m g d_s),
    term by term; the mass's is not its weight term alone (it carries the dynamics' multipliers)."""
    cfg, solver = wheel_gait.config, build_solver(wheel_gait.config)
    sens = parametric_sensitivities(wheel_gait, solver=solver)
    resistive = motor_constants(cfg, solver.robot).resistive
    e_res = wheel_gait.h * float(((wheel_gait.u[1:] ** 2) * resistive).sum())
    weight = wheel_gait.total_mass * GRAVITY * wheel_gait.step_length
    assert sens["ra_over_kt2"].derivative == pytest.approx(e_res / (cfg.ra_over_kt2 * weight), rel=1e-9)
    assert sens["wheel_reduction"].derivative == pytest.approx(
        -2.0 * wheel_resistive_energy(wheel_gait, solver) / (sens["wheel_reduction"].value * weight), rel=1e-12)
    weight_term = -wheel_gait.cost_of_transport / wheel_gait.total_mass
    assert abs(sens["added_mass"].derivative - weight_term) > 0.5 * abs(weight_term)


def test_bad_parameters_are_refused_naming_the_field(point_mass_gait):
    with pytest.raises(ConfigError, match="parameter='mass'.*added_mass"):
        parametric_sensitivities(point_mass_gait, ("mass",))
    with pytest.raises(ConfigError, match="wheel_reduction.*only a wheel"):
        parametric_sensitivities(point_mass_gait, ("wheel_reduction",))
    with pytest.raises(ConfigError, match="step"):
        finite_difference(point_mass_gait, "added_mass", step=-1.0)


def test_the_cli_prints_each_derivative_of_a_gait_file(wheel_gait_file, wheel_gait, capsys):
    assert main(["parametric", str(wheel_gait_file), "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()[1:]]
    expected = parametric_sensitivities(wheel_gait)
    assert [r["parameter"] for r in rows] == list(PARAMETERS)
    for r in rows:
        assert r["derivative"] == pytest.approx(expected[r["parameter"]].derivative, rel=1e-9)


def test_a_gear_ratio_whose_limits_follow_the_motor_adds_the_rate_bounds_share():
    """The 0.5 kg wheel saturates its rate bound: with the wheel's limits following its motor (torque ~ N_r, rate ~
    1 / N_r) the rate bound's multipliers add to d c_et / d N_r, and a central difference of re-solved optima
    (every limit moved with the ratio) agrees. Measured (N = 20, v* 0.18) on the 1 kg wheel while waypoint 1's
    duplicate rows were stated: -2.743e-4 against -3.019e-4 for the resistive term alone, the difference 1.2e-5
    relative; 1e-4 is 900x below the bound's 9 % share. Without them (issue 41) the 1 kg wheel ends on an optimum
    7 % lower (c_et 0.0512 against 0.0551) inside its rate bound (21.3 of 25.1 rad/s); the 0.5 kg one saturates it:
    -2.207e-4 against -2.694e-4 for the resistive term alone (an 18 % share), the difference 4.9e-6 relative."""
    light = solve_gait(case("wheel").replace(added_mass=0.5))
    assert light.is_optimal()
    sens = parametric_sensitivities(light, ("wheel_reduction", WHEEL_MOTOR_RATIO))
    limits = sens[WHEEL_MOTOR_RATIO].derivative - sens["wheel_reduction"].derivative
    assert limits > 0.05 * abs(sens["wheel_reduction"].derivative)  # a higher ratio lowers the rate limit: that costs
    fd = finite_difference(light, WHEEL_MOTOR_RATIO, compiled=False)
    assert fd.statuses == ("Solve_Succeeded", "Solve_Succeeded")
    assert fd.derivative == pytest.approx(sens[WHEEL_MOTOR_RATIO].derivative, rel=1e-4)


def test_the_radius_derivative_matches_a_central_difference_and_vanishes_with_full_regeneration(wheel_gait):
    """d c_et / d r from lam_g^T dg/d(r^2) (the constraints are affine in r^2) agrees with a central difference of
    re-solved optima where the radius matters (eta_neg 0: only the wheel's positive work is booked, and a larger
    axle inertia turns the same torques at other rates). With eta_neg 1 under the trapezoid rule, and the rate
    bound inactive, the rule books the wheel's energy independently of its inertia (the README's Fig. 8 notes:
    radii 0.05-0.2 m gave the same c_et to 4e-13): d c_et / d r = 0.

    Measured (N = 20, v* 0.18): eta_neg 0, -2.5196e-4 against the difference's -2.5195e-4 (1.8e-5 relative; the
    1 kg eta_neg 1 wheel, which saturates its rate bound, 4.5e-5); the re-solves' noise, ~1e-10 of c_et over a step
    of 1e-4 m, is ~1e-4 of this derivative. 1e-3 sits 20x above the measured error and far below a wrong
    derivative's: a missed factor 2 r, objective scale or sign is off by 50 % and more. eta_neg 1: |r dc/dr| / c_et
    measured 2e-12."""
    from conftest import solved

    regen0 = solved("wheel_regen0")
    s = parametric_sensitivities(regen0, (WHEEL_RADIUS,))[WHEEL_RADIUS]
    assert s.value == pytest.approx(regen0.config.wheel_radius) and s.derivative < 0
    fd = finite_difference(regen0, WHEEL_RADIUS, compiled=False)
    assert fd.statuses == ("Solve_Succeeded", "Solve_Succeeded"), fd
    assert fd.derivative == pytest.approx(s.derivative, rel=1e-3)
    full = parametric_sensitivities(wheel_gait, (WHEEL_RADIUS,))[WHEEL_RADIUS]
    assert abs(full.elasticity) < 1e-8 < abs(s.elasticity) * 1e-3


def test_the_cli_offers_every_parameter_of_the_library():
    from ernie_rws.cli.parametric import PARAMETERS as CLI_PARAMETERS

    assert CLI_PARAMETERS == ALL_PARAMETERS

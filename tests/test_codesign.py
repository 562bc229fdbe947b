"""The wheel's gear ratio, co-designed with the gait (issue 20, item 6): the search on the envelope derivative
brackets its sign change and improves on the start (N = 20, limits following the motor).

Not asserted: that the end is a local minimum of c_et over the ratio. Measured (N = 20, 10 kg wheel, v* 0.18):
J*(N_r) has many branches; from the search's best (N_r 182, 0.051333) re-solves at 0.97 and 1.1 N_r ended at
0.0513285 and 0.050782, both below it."""

from __future__ import annotations

import pytest

from ernie_rws.cli import main
from ernie_rws.errors import ConfigError
from ernie_rws.result import save_gait
from ernie_rws.studies.design.codesign import optimal_ratio
from ernie_rws.studies.design.parametric import WHEEL_MOTOR_RATIO, finite_difference


def test_the_ratio_search_brackets_a_stationary_point_and_improves_on_the_start(wheel_gait):
    search = optimal_ratio(wheel_gait, rtol=0.05)  # a wide bracket: fewer solves in the fast tier
    best = search.best
    assert search.bracketed and best.cost_of_transport < wheel_gait.cost_of_transport
    lo = max((p for p in search.points if p.slope < 0), key=lambda p: p.ratio)
    hi = min((p for p in search.points if p.slope > 0), key=lambda p: p.ratio)
    assert hi.ratio / lo.ratio <= 1.05 + 1e-12 and best in (lo, hi)
    # the envelope derivative at the best point agrees with a central difference of its branch
    fd = finite_difference(best.result, WHEEL_MOTOR_RATIO, compiled=False)
    assert fd.derivative == pytest.approx(best.derivative, rel=1e-3)


def test_the_search_refuses_a_point_mass(point_mass_gait):
    with pytest.raises(ConfigError, match="robot.*wheel"):
        optimal_ratio(point_mass_gait)


def test_the_cli_refuses_a_point_mass_gait_naming_the_field(point_mass_gait, tmp_path, capsys):
    path = save_gait(point_mass_gait, tmp_path / "pm.npz")
    assert main(["codesign", str(path)]) == 2
    assert "result.config.robot='point-mass'" in capsys.readouterr().err


def test_a_radius_search_steps_up_from_a_negative_slope_and_keeps_the_cheapest_optimum():
    """Without regeneration (eta_neg 0) a larger radius lowers c_et at the start (d c_et / d r < 0,
    ``test_parametric.py``): the search steps the radius up by its factor until the slope changes sign or the
    range's top, every visited optimum converged, and the best is the cheapest of them (the search's own range,
    0.05-0.3 m, is cut to 0.13 m here).

    Not asserted: that c_et falls along the way. Measured (N = 20, v* 0.18): from 0.0665743 at 0.1 m the re-solve
    at 0.125 m ends at 0.0665911, on another branch of optima, whose c_et stays 0.0665882 from 0.156 m to 0.3 m
    (|d c_et / d ln r| below 1e-10): there the radius no longer matters, and the start stays the best."""
    from ernie_rws.studies.design.codesign import STEP_FACTOR, optimal_parameter
    from ernie_rws.studies.design.parametric import WHEEL_RADIUS

    from conftest import solved

    start = solved("wheel_regen0")
    search = optimal_parameter(start, WHEEL_RADIUS, (0.05, 0.13))  # a short range: two solves in the fast tier
    values = [p.value for p in search.points]
    assert values[0] == pytest.approx(start.config.wheel_radius) and search.points[0].slope < 0
    assert values[1] == pytest.approx(values[0] * STEP_FACTOR[WHEEL_RADIUS])
    if not search.bracketed:
        assert values == sorted(values) and values[-1] == pytest.approx(0.13)
    assert all(p.status == "Solve_Succeeded" and p.result is not None for p in search.points)
    assert search.best.cost_of_transport == min(p.cost_of_transport for p in search.points)
    assert search.on_bound == any(search.best.value == pytest.approx(b) for b in (0.05, 0.13))


def test_the_cli_searches_the_library_s_design_parameters_in_their_ranges():
    from ernie_rws.cli.codesign import DESIGN
    from ernie_rws.studies.design.codesign import DESIGN_BOUNDS, DESIGN_PARAMETERS

    assert tuple(DESIGN) == DESIGN_PARAMETERS and DESIGN == DESIGN_BOUNDS


def test_a_design_search_refuses_an_unknown_parameter_naming_it(wheel_gait):
    from ernie_rws.studies.design.codesign import optimal_parameter, optimal_wheel

    with pytest.raises(ConfigError, match="parameter='ra_over_kt2'"):
        optimal_parameter(wheel_gait, "ra_over_kt2")
    with pytest.raises(ConfigError, match="parameters="):
        optimal_wheel(wheel_gait, ("wheel_radius", "mu"))


@pytest.mark.slow
def test_the_cli_designs_a_wheel_at_a_box_stationary_point_that_costs_no_more_than_its_point_mass(tmp_path, capsys):
    """``ernie-rws codesign GAIT --parameters wheel_motor_ratio added_mass wheel_radius --compare`` under w_i = v_i
    (N = 20, v* 0.18, the 10 kg eta_neg 1 wheel): at the design every parameter satisfies the box's stationarity
    conditions along its own axis (interior: its last search bracketed a sign change of d c_et / d ln p; on the
    upper bound the slope is negative, on the lower positive), the design costs no more than the start, and no
    more than the point mass of its mass (the wheel may idle: the point-mass gait is a wheel gait of that cost)."""
    import json

    from ernie_rws.solve import solve_gait
    from ernie_rws.studies.design.codesign import DESIGN_BOUNDS

    from problems import case

    start = solve_gait(case("wheel").replace(rate_rule="backward-euler"))
    assert start.is_optimal()
    path = save_gait(start, tmp_path / "wheel.npz")
    code = main(["codesign", str(path), "--parameters", "wheel_motor_ratio", "added_mass", "wheel_radius",
                 "--compare", "--hybrid", "10", "--json", "--out", str(tmp_path / "best.npz")])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == (0 if summary["converged"] and summary["hybrid"]["converged"] else 1)
    hybrid = summary["hybrid"]  # the design on the hybrid transcription, and its point mass there
    assert hybrid["intervals"] == 10 and hybrid["converged"]
    assert hybrid["reduction_percent"] == pytest.approx(
        100 * (1 - hybrid["cost_of_transport"] / hybrid["point_mass_cost_of_transport"]))
    assert summary["cost_of_transport"] <= start.cost_of_transport
    assert summary["point_mass_cost_of_transport"] >= summary["cost_of_transport"] * (1 - 1e-5)
    last = {}
    for name, value, cost, slope in summary["points"]:
        last.setdefault(name, []).append((value, cost, slope))
    for name, value in summary["design"].items():
        lo, hi = DESIGN_BOUNDS[name]
        at = [s for v, c, s in last[name] if v == pytest.approx(value)]
        if value == pytest.approx(hi):
            assert all(s < 0 for s in at), (name, at)
        elif value == pytest.approx(lo):
            assert all(s > 0 for s in at), (name, at)
        else:
            slopes = [s for v, c, s in last[name]]
            assert min(slopes) < 0 < max(slopes), (name, slopes)


def test_a_design_and_its_point_mass_are_re_solved_on_the_hybrid_transcription(wheel_gait, point_mass_gait):
    """hybrid_design: the wheel from its contact-implicit optimum, the point mass from its own optimum and from the
    wheel's hybrid optimum with the wheel dropped, the cheaper kept; both physically consistent gaits of the same
    robots and problems as the contact-implicit ones."""
    from ernie_rws.solve import hybrid_config, solve_hybrid
    from ernie_rws.studies.design.codesign import hybrid_design

    wheel, pm = hybrid_design(wheel_gait, point_mass_gait, 10)
    for hybrid, source in ((wheel, wheel_gait), (pm, point_mass_gait)):
        assert hybrid.success and hybrid.max_constraint_violation < 1e-6
        assert hybrid.config.key() == hybrid_config(source.config, 10).key()
    own = solve_hybrid(hybrid_config(point_mass_gait.config, 10), point_mass_gait)
    assert pm.cost_of_transport <= own.cost_of_transport * (1 + 1e-9)
    alone, none = hybrid_design(wheel_gait, None, 10)
    assert none is None and alone.cost_of_transport == pytest.approx(wheel.cost_of_transport, rel=1e-9)

"""The optimal gaits walk in MuJoCo under the walking controller (50 half steps; 20 with ERNIE_RWS_QUICK=1)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from ernie_rws.simulate.measure import simulate_gait

from conftest import solved
from problems import PAPER_N

HALF_STEPS = 20 if os.environ.get("ERNIE_RWS_QUICK") == "1" else 50
GAITS = {"point_mass_optimal": "point_mass_optimal", "wheel_optimal": "wheel_optimal", "point_mass_v018": "point_mass",
         "wheel_v018": "wheel"}
_WALKS: dict = {}


def walk(name: str, **options):
    """The walk of a solved gait, simulated once per session per option set."""
    key = (name, tuple(sorted(options.items())))
    if key not in _WALKS:
        _WALKS[key] = simulate_gait(solved(GAITS[name], PAPER_N), HALF_STEPS, **options)
    return _WALKS[key]


@pytest.mark.slow
@pytest.mark.parametrize("name", list(GAITS))
def test_optimal_gait_walks_at_the_planned_speed(name):
    """The controller walks the gait the required half steps without a fall, at the plan's mean speed within 5 %."""
    m, _, _ = walk(name)
    assert not m.fell, m.stop_reason
    assert m.half_steps_walked == HALF_STEPS
    assert abs(m.mean_speed / m.planned_speed - 1) < 0.05, (m.mean_speed, m.planned_speed)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(GAITS))
def test_torques_within_limits_and_wheel_rate_bounded(name):
    """Applied torques never exceed Table I's limits; the wheel's rate stays inside its 240 rpm bound."""
    m, _, _ = walk(name)
    for motor, peak in m.peak_torque.items():
        assert peak <= m.torque_limit[motor] + 1e-9
    if "wheel" in m.peak_rate:
        assert m.peak_rate["wheel"] < m.rate_limit["wheel"]


@pytest.mark.slow
def test_simulated_energy_against_both_rate_rules():
    """The two rate rules of eq. (14) differ almost only near touchdown (first/last 10 % of the phase), and the
    simulated walk, measured with the applied torques and simulated rates, costs more than the optimiser's value."""
    m, _, _ = walk("point_mass_optimal")
    rule_gap = m.energy_per_step_plan_rate_v - m.energy_per_step_plan
    assert rule_gap > 0
    assert m.energy_edge_per_step_plan_rate_v - m.energy_edge_per_step_plan > 0.8 * rule_gap
    assert m.cost_of_transport_sim > m.cost_of_transport_plan
    assert 0 < m.energy_edge_per_step_sim < m.energy_per_step_sim


@pytest.mark.slow
def test_cli_prints_the_table_and_json(tmp_path, capsys):
    """``ernie-rws simulate GAIT.npz --json`` walks the gait and prints one JSON object with the listed keys last."""
    from ernie_rws.cli import main
    from ernie_rws.result import save_gait

    path = save_gait(solved("point_mass_optimal", PAPER_N), tmp_path / "pm.npz")
    html = tmp_path / "walk.html"
    code = main(["simulate", str(path), "--steps", "6", "--json", "--html", str(html)])
    out = capsys.readouterr().out.strip().splitlines()
    payload = json.loads(out[-1])
    for key in ("half_steps_walked", "fell", "stop_reason", "mean_speed", "planned_speed", "cost_of_transport_sim",
                "cost_of_transport_plan", "feedback_effort", "max_floquet_modulus"):
        assert key in payload
    assert code == 0 and payload["half_steps_walked"] == 6 and payload["fell"] is False
    assert payload["max_floquet_modulus"] is None
    assert html.stat().st_size > 10_000


def test_cli_refuses_a_non_optimal_gait_and_still_prints_json(tmp_path, capsys):
    """A gait file that is not an optimum exits non-zero with the reason, and the last line is still the JSON."""
    from dataclasses import replace

    from ernie_rws.cli import main
    from ernie_rws.result import save_gait

    path = save_gait(replace(solved("point_mass_optimal"), success=False, status="Maximum_Iterations_Exceeded"), tmp_path / "bad.npz")
    code = main(["simulate", str(path), "--json"])
    captured = capsys.readouterr()
    assert code != 0 and "not an optimum" in captured.err
    assert json.loads(captured.out.strip().splitlines()[-1])["half_steps_walked"] == 0


@pytest.mark.slow
def test_pushed_walk_is_not_the_unpushed_walk():
    """A 5 N s forward push at mid-stance changes the hip's speed (the push reaches the plant)."""
    gait = solved("point_mass_optimal", PAPER_N)
    from ernie_rws.simulate.run import Push, Walker

    speeds = []
    for impulse in (0.0, 5.0):
        w = Walker(gait)
        w.reset_to_plan()
        log = w.run(2, pushes=(Push(impulse, 0),))
        speeds.append(np.asarray(log.v)[-1][0])
    assert abs(speeds[1] - speeds[0]) > 1e-3

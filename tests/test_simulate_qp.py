"""The whole-body QP walking controller (ernie_rws/simulate/qp.py) on the committed hybrid point-mass gait."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ernie_rws.cli import main
from ernie_rws.errors import ConfigError
from ernie_rws.result import load_gait
from ernie_rws.simulate.controller import WalkingController
from ernie_rws.simulate.qp import QPGains
from ernie_rws.simulate.robustness import QP_PLAN, Trial, TrialStore, build_cases, run_trial
from ernie_rws.simulate.run import Push, Walker

GAITS = Path(__file__).resolve().parent / "data" / "gaits"
POINT_MASS = GAITS / "point_mass_10kg_optimal_hybrid.npz"
ROBUSTNESS_FULL = Path(__file__).resolve().parents[1] / "docs" / "reproduction" / "robustness_full"


@pytest.fixture(scope="module")
def gait():
    return load_gait(POINT_MASS)


def _plan_state(walker: Walker, gait, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The plan's waypoint k (canonical, leg 1 in stance), in the walker's coordinate order."""
    order = [gait.coordinate_names.index(n) for n in walker.robot.coordinate_names]
    return gait.q[k, order].copy(), gait.v[k, order].copy()


def test_qp_force_stays_in_the_cone_and_torques_within_limits(gait):
    """Where the computed torque needs the foot to push outside its friction cone, the QP's foot force lies in the
    controller's pyramid above its least load, its torques within the limits, and (a, lam, u) obey the equations of
    motion and the stance foot's acceleration constraint."""
    walker = Walker(gait, controller="qp")
    c, g = walker.controller, walker.controller.qp_gains
    q, v = _plan_state(walker, gait, 5)
    v[walker.robot.index("left_hip")] += 2.0  # [rad/s] a stance-hip rate error (as after a disturbance)
    c.since_touchdown = 1.0  # [s] mid-stance: the landing's load floor is not in force
    _, _, _ = WalkingController.compute(c, q, v)
    hzd = c.foot_force.copy()
    assert abs(hzd[0]) > g.mu * hzd[1]  # the state does discriminate: the pinned-foot law leaves the cone
    u, _, _ = c.compute(q, v)
    sol = c.last
    assert sol.pinned and c.relaxed_updates == 0 and c.fallback_updates == 0
    assert sol.lam[1] >= g.normal_min - 1e-3
    assert abs(sol.lam[0]) <= g.mu * sol.lam[1] + 1e-3
    assert np.all(np.abs(sol.u) <= walker.limits + 1e-6)
    np.testing.assert_allclose(u, sol.u, atol=1e-6)  # within the limits by the QP, not by a clip afterwards
    _, M, b, J, jdv, _ = c._dynamics(q, v)
    np.testing.assert_allclose(M @ sol.a + b, c.B @ sol.u + J.T @ sol.lam, atol=1e-3)  # [N, N m]
    np.testing.assert_allclose(J @ sol.a + jdv, -g.foot_damping * (J @ v), atol=1e-4)  # [m/s^2]


def test_qp_is_the_computed_torque_where_no_constraint_binds(gait):
    """On the plan's own stance states (the force well inside the cone, the torques inside their limits) the QP
    gives the virtual constraints' computed torque: it departs from that law only where the contact needs it."""
    walker = Walker(gait, controller="qp")
    c = walker.controller
    c.since_touchdown = 1.0
    for k in (2, 5, 10, 20):
        q, v = _plan_state(walker, gait, k)
        u_hzd, _, _ = WalkingController.compute(c, q, v)
        u_qp, _, _ = c.compute(q, v)
        np.testing.assert_allclose(u_qp, u_hzd, atol=0.05)  # [N m] of limits of 40 N m


def test_pushed_walk_recovers_under_the_qp(gait):
    """A 3 N s forward push at mid-stance of the third half step slides the computed-torque controller's stance foot
    beyond 5 mm; under the QP the robot recovers and walks on."""
    push = (Push(3.0, 2, 0.5),)
    hzd = Walker(gait)
    hzd.reset_to_plan()
    assert hzd.run(5, pushes=push, record=False).fall_mode == "slip"
    qp = Walker(gait, controller="qp")
    qp.reset_to_plan()
    log = qp.run(6, pushes=push, record=False)
    assert not log.fell, log.stop_reason
    assert len(log.half_steps) == 6


def test_qp_walks_the_hybrid_gait_undisturbed(gait):
    """Undisturbed, the QP walks the hybrid point-mass gait from its touchdown state for six half steps at the
    planned step length (within 5 %), every stance force the QP planned inside its pyramid, no QP left unsolved."""
    walker = Walker(gait, controller="qp")
    c, g = walker.controller, walker.controller.qp_gains
    forces = []
    compute = c.compute

    def watched(q, v):
        out = compute(q, v)
        if c.last.contact and c.last.pinned:
            forces.append(c.last.lam.copy())
        return out

    c.compute = watched
    walker.reset_to_plan()
    log = walker.run(6, record=False)
    assert not log.fell, log.stop_reason
    lengths = np.array([h.x1 - h.x0 for h in log.half_steps[1:]])
    np.testing.assert_allclose(lengths, walker.ref.step_length, rtol=0.05)
    lam = np.array(forces)
    assert len(lam) > 1000 and c.fallback_updates == 0
    assert np.all(lam[:, 1] >= g.normal_min - 1e-3) and np.all(np.abs(lam[:, 0]) <= g.mu * lam[:, 1] + 1e-3)


def test_a_restarted_walk_repeats_itself_exactly(gait):
    """A walk restarted from the plan gives the same torques to the last bit: the QP's warm starts do not carry over
    from one walk (or robustness trial) to the next."""
    walker = Walker(gait, controller="qp")
    runs = []
    for _ in range(2):
        walker.reset_to_plan()
        runs.append(np.array(walker.run(2).u))
    assert runs[0].shape == runs[1].shape and np.array_equal(runs[0], runs[1])


def test_qp_bad_input_names_the_field():
    """A QP weight out of range and an unknown controller are refused with the field, its value and what is allowed."""
    with pytest.raises(ConfigError, match="QPGains.mu"):
        QPGains(mu=0.0)
    with pytest.raises(ConfigError, match="QPGains.w_torque"):
        QPGains(w_torque=-1.0)
    with pytest.raises(ConfigError, match="controller.*one of"):
        Walker(load_gait(POINT_MASS), controller="mpc")


def test_simulate_cli_single_trial_json(capsys):
    """`simulate GAIT --controller qp --step-height H --json` prints one JSON line with fell, half_steps_walked,
    failure_mode and cost_of_transport_sim; a terrain given twice is refused naming both switches."""
    code = main(["simulate", str(POINT_MASS), "--controller", "qp", "--step-height", "-0.005", "--steps", "4", "--json"])
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and payload["fell"] is False and payload["failure_mode"] is None
    assert payload["half_steps_walked"] == 4 and payload["controller"] == "qp"
    assert payload["cost_of_transport_sim"] > 0.0
    assert main(["simulate", str(POINT_MASS), "--rough", "0.005", "--step-height", "0.01", "--steps", "4"]) == 2
    assert "--rough/--step-height" in capsys.readouterr().err


def test_simulate_help_hides_the_experiment_switches(capsys):
    """`simulate --help` leaves out the finished studies' switches (--contact, --beyond, ...); `--help-all` lists them."""
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    short = capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["simulate", "--help-all"])
    full = capsys.readouterr().out
    for flag in ("--contact", "--beyond", "--swing", "--no-foot-falls", "--reduced", "--floquet-dir"):
        assert flag not in short and flag in full
    assert "--controller" in short and "--rough" in short


@pytest.mark.slow
def test_qp_walks_a_rough_terrain_seed(gait):
    """The QP walks the point mass 50 half steps over sigma 5 mm rough terrain (seed 10, a trial of the committed
    robustness_qp store) from its settled walk, where the hzd law's stance foot slid in the committed full run."""
    plan = replace(QP_PLAN, kinds=("rough",))
    trial = Trial("rough", 0.005, seed=10)
    base = [r for r in TrialStore(ROBUSTNESS_FULL).of_case("point_mass_10kg_optimal_hybrid", "point_mass")
            if r["trial_key"] == trial.key()]
    assert base and not base[0]["survived"]  # the hzd controller fell on this terrain
    case = build_cases({"point_mass_10kg_optimal_hybrid": gait}, plan, extra={"controller": "qp"})[0]
    outcome = run_trial(case, trial)
    assert outcome.survived, outcome.stop_reason
    assert outcome.half_steps == plan.rough_half_steps

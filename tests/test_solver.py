"""The solver's plans and its two evaluation paths: exact energy split, warm starts, compiled code."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws import codegen
from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError
from ernie_rws.model import GRAVITY
from ernie_rws.solve import build_solver
from ernie_rws.studies.seed_labels import wheel_seeds
from ernie_rws.transcription.seeds import COLD, NEIGHBOUR

from conftest import solved
from problems import case


def test_reported_cost_is_the_nlp_objective(wheel_gait):
    """With the exact split the sharp-switch c_et of eq. (13) is the NLP's own objective at the optimum."""
    nlp_cost = wheel_gait.stages[-1]["cost_of_transport"]
    assert wheel_gait.cost_of_transport == pytest.approx(nlp_cost, rel=1e-7)


def test_split_and_blend_agree_within_the_blend_bias():
    """The paper's blend (energy="blend") and the exact split reach the same gait: the split's sharp cost is
    no higher, and the blend's smoothed cost sits below it by at most the blend's bias over |u w| < delta."""
    split = solved("wheel_regen0")
    cfg = case("wheel_regen0").replace(energy="blend")
    blend = build_solver(cfg).solve(cfg)
    assert blend.is_optimal(), blend.status
    assert split.cost_of_transport <= blend.cost_of_transport * (1 + 1e-4)
    # |p eta_blend(p) - p eta_sharp(p)| <= delta / 4 for |p| < delta (eta_pos - eta_neg <= 1), zero outside;
    # summed over the motors and the half step's duration
    bias = split.duration * len(split.actuator_names) * cfg.eta_band / 4 / (split.total_mass * GRAVITY * split.step_length)
    assert blend.cost_of_transport_smooth >= split.cost_of_transport - bias - 1e-4 * split.cost_of_transport
    assert abs(blend.cost_of_transport - split.cost_of_transport) <= 2e-3 * split.cost_of_transport


def test_split_refuses_eta_pos_below_eta_neg():
    """The split equals eq. (13) only for eta_pos >= eta_neg: anything else is refused, naming the field."""
    with pytest.raises(ConfigError, match="eta_neg_wheel.*eta_pos"):
        ProblemConfig(eta_pos=0.9, eta_neg_wheel=1.0)
    ProblemConfig(eta_pos=0.9, eta_neg_wheel=1.0, energy="blend")  # the blend has no such restriction


def test_warm_start_from_the_neighbouring_speed_pays(wheel_gait):
    """Seeded from the v* = 0.18 optimum (primal and dual), the v* = 0.19 problem converges in under half the
    iterations of its cold solve, to the same optimum."""
    cfg = case("wheel").replace(speed=0.19)
    solver = build_solver(cfg)
    warm = solver.solve(cfg, wheel_gait)
    cold = solver.solve(cfg)
    assert warm.is_optimal() and cold.is_optimal()
    assert warm.iterations < 0.5 * cold.iterations, (warm.iterations, cold.iterations)
    assert warm.cost_of_transport == pytest.approx(cold.cost_of_transport, rel=1e-4)


def test_the_seed_says_which_plan_runs(wheel_gait):
    """A neighbouring optimum starts near the end of the homotopy; a constructed seed (a wheel kick) runs it all."""
    from ernie_rws.transcription.seeds import seed_from_result

    solver = build_solver(case("wheel"))
    neighbour = seed_from_result(wheel_gait, case("wheel"), solver.robot)
    assert neighbour.start == NEIGHBOUR and neighbour.duals is not None
    kick = dict(wheel_seeds(case("wheel"), wheel_gait))["wheel-kick:result"]
    assert kick.start == COLD
    r = solver.solve(case("wheel"), kick)
    assert [s["eps"] for s in r.stages][:2] == [1e-1, 1e-4]


def test_energy_model_and_rate_rule_enter_the_store_key():
    """A store never mixes formulations: the energy model and the rate rule change the configuration's key."""
    cfg = ProblemConfig()
    keys = {cfg.key(), cfg.replace(energy="blend").key(), cfg.replace(rate_rule="backward-euler").key()}
    assert len(keys) == 3


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler on this machine")
def test_a_new_structure_solves_while_its_library_compiles_and_both_paths_give_the_same_iterates(monkeypatch, tmp_path):
    """With an empty cache the first solve runs on the virtual machine while a background process compiles;
    the next solve uses the library: the same iterations, c_et and path. A solver built later, waiting for
    its library (``wait=True``), loads the cached one instead of compiling again. One compile serves the
    three (each costs about 20 s of one core)."""
    from ernie_rws.solve import cache
    from ernie_rws.solve import solver as solve_module

    monkeypatch.setenv("ERNIE_RWS_CACHE", str(tmp_path))
    cfg = ProblemConfig(robot="point-mass", added_mass=10.0, speed=0.18, N=15)
    solver = build_solver(cfg, compiled=True, wait=False)
    assert solver.library is None and solver.compiling is not None
    first = solver.solve(cfg)
    assert solver.compiling is None or solver.compiling.wait(timeout=600) == 0
    second = solver.solve(cfg)
    assert solver.library is not None and solver.library.startswith(str(tmp_path))
    assert first.is_optimal() and second.is_optimal()
    assert [s["iterations"] for s in first.stages] == [s["iterations"] for s in second.stages]
    assert second.cost_of_transport == pytest.approx(first.cost_of_transport, rel=1e-9, abs=0)
    np.testing.assert_allclose(second.q, first.q, rtol=0, atol=1e-9)
    # a new process's solver (the in-process cache cleared) that waits for its library finds it on disk
    monkeypatch.setattr(solve_module, "_SOLVERS", {})
    libraries = sorted(tmp_path.glob("*.so"))
    waited = build_solver(cfg, compiled=True, wait=True)
    assert waited.library == solver.library and waited.compiling is None
    assert sorted(tmp_path.glob("*.so")) == libraries
    # ... and restores its transcription without building the graph: the same iterates as the library's
    assert waited.numeric.nlp is None
    again = waited.solve(cfg)
    assert [s["iterations"] for s in again.stages] == [s["iterations"] for s in second.stages]
    np.testing.assert_array_equal(again.q, second.q)
    assert again.cost_of_transport == second.cost_of_transport and again.violations == second.violations
    # the graph, built when asked for, is the library's: g agrees at the optimum
    x, p = waited.numeric.pack(again.q, again.v, again.u, again.lam, again.t[1]), waited.numeric.parameters(1e-6)
    g_library = np.asarray(waited.numeric.functions["g"](x, p)).ravel()
    assert waited.transcription.nlp is not None and waited.numeric is waited.transcription
    np.testing.assert_allclose(np.asarray(waited.transcription.functions["g"](x, p)).ravel(), g_library, rtol=0, atol=1e-12)
    # no restore from a state whose library is gone, nor from another source of the package
    monkeypatch.setattr(solve_module, "_SOLVERS", {})
    monkeypatch.setattr(cache.version, "SOURCE_HASH", "another checkout")
    assert build_solver(cfg, compiled=True, wait=True).numeric.nlp is not None
    monkeypatch.setattr(solve_module, "_SOLVERS", {})
    for path in tmp_path.glob("*.so"):
        path.unlink()
    rebuilt = build_solver(cfg, compiled=False)
    assert rebuilt.library is None and rebuilt.numeric.nlp is not None
    assert cache.restore_numeric(cache.numeric_key(cfg, rebuilt.robot), cfg, rebuilt.robot, type(rebuilt.numeric)) is None

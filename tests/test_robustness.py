"""Robustness study (issue 18): fall criteria, the trial store, the sweeps' summaries; walks in the slow tier."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.simulate.robustness import (
    REDUCED_PLAN,
    SweepPlan,
    Trial,
    TrialStore,
    clopper_pearson,
    margins,
    reduced_trials,
    survival,
)
from ernie_rws.simulate.run import FALL_MODES, Push, rough_terrain

from conftest import solved
from problems import PAPER_N


# -- fast: plans, store, statistics ---------------------------------------------------------------------------
def test_default_plan_is_the_issues_full_grid():
    """The CLI's default grids are issue 18's: steps 0-40 mm by 1 mm, pushes 0-20 N s by 0.5 N s at 5 phases,
    3 sigmas x 100 seeds x 50 half steps."""
    plan = SweepPlan()
    assert len(plan.step_heights) == 41 and plan.step_heights[1] == pytest.approx(0.001) and plan.step_heights[-1] == pytest.approx(0.04)
    assert len(plan.push_impulses) == 41 and plan.push_impulses[-1] == pytest.approx(20.0)
    assert len(plan.push_phases) == 5
    assert plan.rough_sigmas == (0.002, 0.005, 0.010) and plan.rough_seeds == 100 and plan.rough_half_steps == 50
    rough = [t for t in plan.trials() if t.kind == "rough"]
    assert len(rough) == 300 and len({t.key() for t in plan.trials()}) == len(plan.trials())


def test_reduced_run_walks_the_targets_first():
    """The reduced run starts with rough terrain at 5 mm, then the steps, and keeps 20 seeds at 5 mm."""
    trials = reduced_trials(REDUCED_PLAN)
    assert trials[0].kind == "rough" and trials[0].magnitude == pytest.approx(0.005)
    assert sum(1 for t in trials if t.kind == "rough" and t.magnitude == pytest.approx(0.005)) == 20
    kinds = [t.kind for t in trials]
    assert kinds.index("step_down") < kinds.index("push_forward")


@pytest.mark.parametrize("field, value", [("settle", 3), ("survive", 0), ("kinds", ("jump",)), ("push_phases", (1.2,))])
def test_bad_plan_is_refused_naming_the_field(field, value):
    """A sweep plan with an odd settle, no survival horizon, an unknown kind or a phase outside [0, 1) is refused."""
    with pytest.raises(ConfigError, match=field):
        SweepPlan(**{field: value})


def test_bad_trial_and_push_are_refused():
    """Unknown trial kinds, non-finite magnitudes and push phases outside [0, 1) name their field."""
    with pytest.raises(ConfigError, match="Trial.kind"):
        Trial("tilt", 1.0)
    with pytest.raises(ConfigError, match="Trial.magnitude"):
        Trial("step_up", float("nan"))
    with pytest.raises(ConfigError, match="Push.phase"):
        Push(5.0, 1, phase=1.0)


def test_rough_terrain_heights_have_the_asked_spread_and_are_seeded():
    """Rough-terrain footholds are N(0, sigma): 2000 heights at sigma 5 mm have a standard deviation within 5 %
    of 5 mm and a mean within 0.5 mm of 0; the same seed gives the same terrain, another seed another."""
    a = rough_terrain(0.005, 3, 10, 2000)
    z = np.array([t.height for t in a])
    assert abs(z.std() - 0.005) < 0.05 * 0.005 and abs(z.mean()) < 5e-4
    assert [t.step for t in a[:3]] == [10, 11, 12]
    assert rough_terrain(0.005, 3, 10, 5) == a[:5]
    assert rough_terrain(0.005, 4, 10, 5) != a[:5]


def test_clopper_pearson_interval_at_the_edges():
    """All of n survived: the interval's lower end is (alpha/2)^(1/n); none: its upper end is 1 - (alpha/2)^(1/n)."""
    lo, hi = clopper_pearson(20, 20)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 20), rel=1e-9)
    lo, hi = clopper_pearson(0, 20)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 20), rel=1e-9)
    lo, hi = clopper_pearson(18, 20)
    assert lo < 0.9 < hi


def _rec(kind, mag, survived, mode="", phase=0.0, half_steps=10):
    return {"kind": kind, "magnitude": mag, "survived": survived, "fall_mode": mode, "phase": phase, "half_steps": half_steps}


def test_margin_is_contiguous_and_reports_non_monotone_survival():
    """A fall at 3 mm with a survivor at 5 mm gives the margin 2 mm, the largest survivor 5 mm and the first fall's mode."""
    recs = [_rec("step_down", 0.001 * k, k not in (3, 4), "" if k not in (3, 4) else "slip") for k in range(6)]
    m = margins(recs, "step_down")
    assert m.contiguous == pytest.approx(0.002) and m.largest == pytest.approx(0.005)
    assert m.first_fall == pytest.approx(0.003) and m.first_fall_mode == "slip" and m.trials == 6


def test_survival_counts_survivors_and_modes():
    """Survival at a sigma counts survivors among that sigma's trials only, with the failure modes' counts."""
    recs = [_rec("rough", 0.005, True, half_steps=50)] * 3 + [_rec("rough", 0.005, False, "slip", half_steps=4)] + \
           [_rec("rough", 0.002, False, "pitch", half_steps=1)]
    s = survival(recs, 0.005)
    assert (s.k, s.n) == (3, 4) and s.fraction == 0.75 and s.modes == {"slip": 1}
    assert s.mean_half_steps == pytest.approx((3 * 50 + 4) / 4)


def test_store_resumes_and_skips_a_cut_line(tmp_path):
    """A store reopened sees every trial written before, and a last line cut by a kill is ignored (walked again)."""
    from ernie_rws.simulate.robustness import Case, Outcome

    class _Gait:
        class config:
            robot, has_wheel = "point-mass", False
        speed, step_length, cost_of_transport = 0.17, 0.6, 0.08

    store = TrialStore(tmp_path)
    case = Case("g", _Gait(), "point_mass", SweepPlan())
    trial = Trial("step_up", 0.004)
    store.add(case, trial, Outcome(True, "", 0, 20, 14.0, 0.0, "walked", 1.0))
    with open(store.path, "a") as fh:
        fh.write('{"case": "g | point_mass", "trial_')
    again = TrialStore(tmp_path)
    assert again.has(case, trial) and not again.has(case, Trial("step_up", 0.005))
    assert json.loads(again.path.read_text().splitlines()[0])["survived"] is True


# -- slow: walks ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_foot_lands_on_a_raised_step_during_a_walk():
    """Walking onto a 5 mm step up, the swing foot's touchdown is on the step: the new stance foot is at 5 mm
    (within 1 mm) when the walk detects it, not on the floor beneath."""
    from ernie_rws.simulate.run import TerrainStep, Walker

    w = Walker(solved("point_mass_optimal", PAPER_N))
    w.reset_to_plan()
    log = w.run(1, terrain=(TerrainStep(0.005, 0),))
    assert len(log.half_steps) == 1 and w.stance == 1, log.stop_reason
    foot = w.sim.foot_positions()[w.stance]
    assert foot[1] == pytest.approx(0.005, abs=1e-3)


@pytest.mark.slow
def test_a_hard_backward_push_is_a_fall_with_its_mode_and_half_step():
    """An undisturbed 4-half-step walk has no fall; a 20 N s backward push at mid-stance of half step 1 ends the
    walk with a fall whose mode is one of FALL_MODES, in half step 2 or later (the push's or after)."""
    from ernie_rws.simulate.run import Walker

    w = Walker(solved("point_mass_optimal", PAPER_N))
    w.reset_to_plan()
    assert not w.run(4, record=False).fell
    w.reset_to_plan()
    log = w.run(6, record=False, pushes=(Push(-20.0, 1),))
    assert log.fell and log.fall_mode in FALL_MODES and log.fall_step >= 2, log.stop_reason


@pytest.mark.slow
def test_balance_controller_uses_the_wheel_within_its_limits():
    """The balancing wheel walks the wheel optimum 6 half steps without a fall, its torque within 20 N m and its
    rate within the 240 rpm bound, and spends a different wheel energy than the wheel following its plan."""
    from ernie_rws.simulate.measure import simulate_gait

    gait = solved("wheel_optimal", PAPER_N)
    m_b, _, log_b = simulate_gait(gait, 6, wheel_mode="balance")
    m_p, _, log_p = simulate_gait(gait, 6, wheel_mode="plan")
    assert not m_b.fell, m_b.stop_reason
    assert m_b.peak_torque["wheel"] <= m_b.torque_limit["wheel"] + 1e-9
    assert m_b.peak_rate["wheel"] < m_b.rate_limit["wheel"]
    assert abs(log_b.wheel_energy - log_p.wheel_energy) > 0.01 * abs(log_p.wheel_energy)


@pytest.mark.slow
def test_reduced_sweep_stores_every_trial_and_resumes(tmp_path):
    """A small sweep stores one record per trial with an outcome and, for falls, a mode; run again it walks nothing."""
    from ernie_rws.simulate.robustness import run_sweep

    plan = SweepPlan(step_heights=(0.0, 0.03), push_impulses=(20.0,), push_phases=(0.5,), rough_sigmas=(0.005,), rough_seeds=1,
                     rough_half_steps=3, kinds=("step_down", "push_backward", "rough"), settle=4, survive=3)
    gaits = {"pm": solved("point_mass_optimal", PAPER_N)}
    store = run_sweep(gaits, plan, tmp_path, progress=lambda *_: None)
    recs = store.of_case("pm", "point_mass")
    assert len(recs) == len(plan.trials())
    for r in recs:
        assert r["survived"] or r["fall_mode"] in FALL_MODES
    zero = next(r for r in recs if r["kind"] == "step_down" and r["magnitude"] == 0.0)
    assert zero["survived"] and zero["half_steps"] == plan.survive
    lines = []
    run_sweep(gaits, plan, tmp_path, progress=lines.append)
    assert lines[0].startswith("0 trials to walk")


def test_cli_robustness_needs_a_store(capsys):
    """``ernie-rws simulate GAIT --robustness`` without ``--store`` exits 2 and names the option."""
    from ernie_rws.cli import main

    assert main(["simulate", "missing.npz", "--robustness"]) == 2
    assert "--store" in capsys.readouterr().err


def test_cli_writes_the_report_from_a_store_without_walking(tmp_path):
    """The robustness section is written from stored trials alone: survival with its interval, margins, failure modes."""
    from ernie_rws.simulate.robustness import Case, Outcome
    from ernie_rws.simulate.robustness_report import write_robustness_report

    class _Gait:
        class config:
            robot, has_wheel = "point-mass", False
        speed, step_length, cost_of_transport = 0.17, 0.6, 0.08

    store = TrialStore(tmp_path)
    case = Case("pm", _Gait(), "point_mass", SweepPlan())
    for seed in range(4):
        store.add(case, Trial("rough", 0.005, seed=seed), Outcome(seed < 3, "" if seed < 3 else "slip", 0 if seed < 3 else 2,
                                                                   50 if seed < 3 else 1, 14.0, 0.0, "", 1.0))
    for k in range(3):
        store.add(case, Trial("step_down", 0.001 * k), Outcome(k < 2, "" if k < 2 else "lift_off", 0 if k < 2 else 1, 10, 14.0, 0.0, "", 1.0))
    text = write_robustness_report(store, tmp_path, plan=REDUCED_PLAN, reduced=True).read_text()
    assert "| pm | point mass | 5 | 3/4 | 0.75 |" in text
    assert "**reduced**" in text and "lift_off" in text
    assert (tmp_path / "robustness_survival.png").stat().st_size > 5000


def test_the_report_describes_a_plan_of_one_step_height_without_failing():
    """A plan of a single step height (e.g. only 20 mm) has no increment: the report says so (it raised on the empty
    np.diff before)."""
    from ernie_rws.simulate.robustness_report import _steps

    assert _steps((0.02,)) == "20 mm only"
    assert _steps((0.0, 0.002, 0.004)) == "0-4 mm in 2 mm increments"


def test_the_report_tables_the_fitted_multipliers_with_their_interval_fit_and_falls(tmp_path):
    """A fitted stride map (``stability.fit_map`` on an affine map) goes into floquet_fit.json and the report's fit
    table: each amplitude's largest modulus with its bootstrap interval, the worst R^2, both residuals, and the
    perturbed strides that fell; a case whose settling walk fell is a row with its error."""
    from ernie_rws.simulate.robustness_report import FIT_FILE, _floquet_fit_section, fit_record
    from ernie_rws.simulate.stability import RegressionResult, fit_map

    M = np.array([[0.5, 0.2], [-0.1, 0.3]])
    rng = np.random.default_rng(0)
    fits = [fit_map(lambda x: M @ x, np.zeros(2), np.full(2, 1e-2 * s), 12, rng, scale=s) for s in (1.0, 4.0)]
    fits[1].falls = 3
    r = RegressionResult(fits, 0.0, np.zeros(2), 0.0, np.zeros(2), 1e-17, ("pitch", "dpitch"))
    (tmp_path / FIT_FILE).write_text(json.dumps({"pm | point_mass": fit_record(r),
                                                  "w | wheel_balance": {"error": "fell (slip) in half step 3"}}))
    text = "\n".join(_floquet_fit_section(tmp_path))
    top = np.abs(np.linalg.eigvals(M)).max()
    assert f"| pm, point mass | {top:.3f} ({top:.3f}-{top:.3f}) | {top:.3f} ({top:.3f}-{top:.3f}) |" in text
    assert "1.000 (1.00), 1.000 (1.00)" in text and "(3 perturbed strides fell)" in text
    assert "a = 1, 4" in text and "6 strides per coordinate" in text
    assert "fell (slip) in half step 3 |" in text


def test_per_case_floquet_records_are_resumable_and_a_fall_is_a_record(tmp_path):
    """The Floquet runs of every case (``_per_case``, behind floquet_cases and floquet_fit_cases) write one record per
    case and controller, a fall as its error, and a re-run computes only the cases not yet in the file."""
    from ernie_rws.errors import SimulationError
    from ernie_rws.simulate.robustness_report import _per_case

    class _Gait:
        class config:
            robot, has_wheel = "wheel", True

    calls = []

    def compute(gait, progress=None, wheel_mode=None):
        calls.append(wheel_mode)
        if wheel_mode == "balance":
            raise SimulationError("fell (slip) in half step 3")
        return {"max_modulus": 0.5}

    path = tmp_path / "f.json"
    _per_case({"w": _Gait()}, path, "test", compute, dict, progress=lambda *_: None)
    records = json.loads(path.read_text())
    assert records == {"w | wheel_plan": {"max_modulus": 0.5}, "w | wheel_balance": {"error": "fell (slip) in half step 3"}}
    _per_case({"w": _Gait(), "w2": _Gait()}, path, "test", compute, dict, progress=lambda *_: None)
    assert len(calls) == 4 and set(json.loads(path.read_text())) == {"w | wheel_plan", "w | wheel_balance",
                                                                     "w2 | wheel_plan", "w2 | wheel_balance"}


def test_the_qp_report_compares_the_same_trials_and_reads_the_targets(tmp_path):
    """The QP run's report counts only trials both stores walked, and reads issue 40's targets from the store: 20 mm
    steps walked or not, a push margin against twice the baseline's best at that phase, rough survival by its interval."""
    from ernie_rws.simulate.robustness import QP_PLAN, Case, Outcome
    from ernie_rws.simulate.robustness_report import write_robustness_report

    class _Gait:
        class config:
            robot, has_wheel = "point-mass", False
        speed, step_length, cost_of_transport = 0.17, 0.6, 0.08

    def add(store, trial, survived, mode="slip"):
        store.add(Case("pm", _Gait(), "point_mass", QP_PLAN), trial,
                  Outcome(survived, "" if survived else mode, 0 if survived else 1, 20 if survived else 0, 14.0, 0.0, "", 1.0))

    qp, hzd = TrialStore(tmp_path / "qp"), TrialStore(tmp_path / "hzd")
    for seed in range(3):
        add(qp, Trial("rough", 0.005, seed=seed), True)
        add(hzd, Trial("rough", 0.005, seed=seed), seed == 0)
    add(hzd, Trial("rough", 0.005, seed=7), True)  # walked by the baseline only: left out of the comparison
    for h in (0.0, 0.01, 0.02):
        add(qp, Trial("step_down", h), True)
        add(hzd, Trial("step_down", h), h == 0.0)
    for p in (2.5, 5.0, 7.5):
        add(qp, Trial("push_forward", p, phase=0.5), p <= 5.0)
        add(hzd, Trial("push_forward", p, phase=0.5), p <= 2.5)
    text = write_robustness_report(qp, tmp_path / "qp", plan=QP_PLAN, grid="qp", baseline=hzd).read_text()
    assert "| pm | point mass | rough sigma 5 mm: survived | - | 1/3 | 3/3 | 3 |" in text
    assert "| pm | point mass | step down margin [mm] | - | 0 | >= 20 | 3 |" in text
    assert "| pm | point mass | 20 mm step down walked | walked | met |" in text
    assert "| pm | point mass | push forward at 0.5: >= 5 N s (2 x 2.5) | 5 | met |" in text
    assert "QP_PLAN" in text and "model errors: none walked" in text
    assert "3/3 (95 % CI 0.29-1.00) | not determined |" in text

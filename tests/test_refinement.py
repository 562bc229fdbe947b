"""The refine pass (ernie_rws.studies.refinement): contact-implicit optima of a study refined on the
hybrid transcription through run_chains, resumed without re-solving, and the orderings checked there."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import shutil

import pytest
from test_report import claims_rows

from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError
from ernie_rws.solve import solve_hybrid
from ernie_rws.studies import ResultStore, run_chains
from ernie_rws.studies.ordering import WHEEL_ABOVE_POINT_MASS, ordering_violations
from ernie_rws.studies.refinement import as_robot, hybrid_study, refine_pass_tasks, rule_pairs
from ernie_rws.studies.reporting.dataset import DatasetStore, load_dataset, rows_from_store, write_dataset
from ernie_rws.studies.reporting.grades import Grader
from ernie_rws.studies.reporting.report import (
    HYBRID_COLUMN,
    PAPER_FORMULATION_COLUMN,
    claims_table,
    hybrid_claims,
    write_hybrid_report,
)
from ernie_rws.studies.reproduce import PARTS, Plan, parse_parts, reproduction_plan, run_hybrid_grid_pass
from ernie_rws.studies.storage.readback import reduction_percent, study_points
from ernie_rws.studies.storage.records import attempt_record
from ernie_rws.studies.study import Case, Study

from problems import SPEED, case

N_H = 10


def _study() -> Study:
    """The fast tier's point mass and 10 kg wheel (eta_neg 1) at v* 0.18 as a one-point Fig. 5."""
    pm, wheel = case("point_mass"), case("wheel")
    return Study("fig5", "speed", (SPEED,), (Case("10 kg point mass", pm), Case("10 kg RWS", wheel, "10 kg point mass")))


class Counting:
    """A hybrid solve (on CasADi's virtual machine while the library compiles) that counts its calls."""

    def __init__(self):
        self.calls = []

    def __call__(self, config, seed=None, feasible=False):
        self.calls.append((config.key(), seed.config.key()))
        return solve_hybrid(config, seed, feasible=feasible)


def _run(store, solve):
    groups, task = refine_pass_tasks(rule_pairs([_study()]), N_H)
    with cf.ThreadPoolExecutor(1) as pool:  # the run_chains machinery, in this process (no spawn, no rebuild)
        return run_chains(groups, store, solve=solve, solve_chain=task, executor=pool, progress=False,
                          skip_stored=False, raise_on_error=False)


@pytest.fixture(scope="module")
def refined_store(tmp_path_factory, point_mass_gait, wheel_gait):
    store = ResultStore(tmp_path_factory.mktemp("refine") / "store")
    store.put(point_mass_gait)
    store.put(wheel_gait)
    solve = Counting()
    report = _run(store, solve)
    return store, solve, report


def test_refine_pass_stores_hybrid_optima_seeded_from_the_contact_implicit_ones(refined_store, point_mass_gait, wheel_gait):
    """Each point of the study gets a converged hybrid result under its own key, seeded from its stored
    contact-implicit optimum (the label names the rate rule and the source's key), the point mass also from
    the wheel's hybrid optimum; the column reads them."""
    store, solve, report = refined_store
    assert not report.errors, report.errors
    hybrid = hybrid_study(_study(), N_H)
    for source, c in zip((point_mass_gait, wheel_gait), hybrid.cases, strict=True):
        config = hybrid.config(c, SPEED)
        result = store.get(config)
        assert result is not None and result.success and result.config.transcription == "hybrid" and result.config.N == N_H
        assert config.key() != source.config.key()
        sha = store.record(source.config)["gait_sha256"][:12]
        assert store.record(config)["attempts"][0]["seed"] == f"refined:trapezoid:{source.config.key()}:{sha}"
    assert len(solve.calls) >= 3
    # the point mass is also solved from the wheel's hybrid optimum, the wheel dropped
    pm_config, wheel_config = (hybrid.config(c, SPEED) for c in hybrid.cases)
    assert f"cross:{wheel_config.key()}" in [a["seed"] for a in store.record(pm_config)["attempts"]]
    assert (pm_config.key(), wheel_config.key()) in solve.calls
    (row,) = [c for c in hybrid_claims(store, [hybrid]) if "eta_neg 1 (Fig. 5)" in c.claim]
    assert row.measured.startswith(f"{row.value:.1f} to {row.value:.1f} % over v* 0.18-0.18 (1 of 1 points)")


def test_refine_pass_resumes_without_solving_again(refined_store):
    """A second run over the same store solves nothing: every (point, seed) pair was tried."""
    store, _, _ = refined_store
    again = Counting()
    report = _run(store, again)
    assert again.calls == [] and not report.errors and report.n_solved == 0


def _copy(store: ResultStore, root) -> ResultStore:
    copy = ResultStore(root)
    for key in store.keys():
        copy.put_files(store.record(key), store.gait_path(key).read_bytes() if store.gait_path(key).is_file() else None)
    return copy


def test_a_source_stored_again_is_refined_again(tmp_path, refined_store, wheel_gait):
    """A contact-implicit optimum replaced in the store (a later pass improved it) is refined again on a
    re-run; the unchanged one is not."""
    store, _, _ = refined_store
    copy = _copy(store, tmp_path / "store")
    copy.put(dataclasses.replace(wheel_gait, seed="improved elsewhere"))
    solve = Counting()
    _run(copy, solve)
    hybrid = hybrid_study(_study(), N_H)
    assert [key for key, _ in solve.calls] == [hybrid.config(hybrid.cases[1], SPEED).key()]


def test_ordering_check_resolves_a_wheel_made_dearer_than_its_point_mass(tmp_path, refined_store):
    """A stored hybrid wheel result made 30 % dearer than its hybrid point mass is solved again from the
    point mass's hybrid optimum with the wheel idling; afterwards the ordering holds or is reported."""
    store, _, _ = refined_store
    hybrid = hybrid_study(_study(), N_H)
    pm_config, wheel_config = (hybrid.config(c, SPEED) for c in hybrid.cases)
    copy = _copy(store, tmp_path / "store")
    pm = copy.get(pm_config)
    wheel = copy.get(wheel_config)
    dear = dataclasses.replace(wheel, cost_of_transport=1.3 * pm.cost_of_transport)
    copy.put(dear, attempts=[*copy.record(wheel_config)["attempts"][:-1], attempt_record(dear, seed=copy.record(wheel_config)["attempts"][-1]["seed"])])
    assert [v.rule for v in ordering_violations(copy, [hybrid])] == [WHEEL_ABOVE_POINT_MASS]
    solve = Counting()
    _run(copy, solve)
    assert solve.calls[0] == (wheel_config.key(), pm_config.key())  # only the broken point, from its bound
    assert set(solve.calls) == {solve.calls[0]}
    seeds = [a["seed"] for a in copy.record(wheel_config)["attempts"]]
    assert seeds[len(seeds) - len(solve.calls)] == f"idle-wheel:{pm_config.key()}"
    fixed = copy.get(wheel_config)
    assert fixed.cost_of_transport < dear.cost_of_transport or ordering_violations(copy, [hybrid])
    assert (fixed.cost_of_transport <= pm.cost_of_transport * (1 + 1e-5)) != bool(ordering_violations(copy, [hybrid]))


def test_idle_wheel_gait_keeps_the_point_mass_motion(refined_store):
    """A hybrid point-mass gait as a wheel gait: same joints, wheel rate minus the pitch rate, no wheel torque."""
    store, _, _ = refined_store
    hybrid = hybrid_study(_study(), N_H)
    pm_config, wheel_config = (hybrid.config(c, SPEED) for c in hybrid.cases)
    pm = store.get(pm_config)
    idle = as_robot(pm, wheel_config)
    ip, iw = idle.coordinate_names.index("pitch"), idle.coordinate_names.index("wheel")
    assert idle.q.shape[1] == pm.q.shape[1] + 1 and (idle.u[:, -1] == 0).all()
    assert (idle.v[:, iw] == -idle.v[:, ip]).all() and idle.impact["v_plus"][iw] == -idle.impact["v_plus"][ip]
    back = as_robot(idle, pm_config)
    assert (back.q == pm.q).all() and back.coordinate_names == pm.coordinate_names


def test_claims_table_leads_with_the_hybrid_column(refined_store):
    store, _, _ = refined_store
    hybrid = hybrid_study(_study(), N_H)
    claims = hybrid_claims(store, [hybrid])
    header = claims_table(claims, hybrid=claims).splitlines()[0]
    assert header.index(HYBRID_COLUMN) < header.index(PAPER_FORMULATION_COLUMN)


def test_only_names_the_parts_and_refuses_others():
    assert parse_parts("paper,refine") == {"paper", "refine"} and parse_parts(None) == set(PARTS)
    with pytest.raises(ConfigError, match=r"only='paper,refines' is not allowed; comma-separated parts of \['paper'"):
        parse_parts("paper,refines")
    plan = reproduction_plan(True, parse_parts("refine"))
    assert plan.chains() == [] and plan.refine == 10 and [s.name for s in plan.hybrid_studies()] == ["optimal", "fig5", "fig7", "fig8"]
    assert [v.label for v in plan.hybrid_variants()] == ["(a) one N_r for every motor: wheel 91:1"]  # quick: (a) only


def test_hybrid_report_reads_converged_points_and_says_what_is_missing(tmp_path, refined_store):
    """The refine pass's report: the hybrid column holds the reduction of the two converged hybrid optima;
    a claim whose case the study does not hold is 'not computed'; the orderings hold."""
    store, _, _ = refined_store
    hybrid = hybrid_study(_study(), N_H)
    pm, wheel = (store.get(hybrid.config(c, SPEED)) for c in hybrid.cases)
    text = write_hybrid_report(store, tmp_path / "hybrid-claims.md", [_study()], [hybrid]).read_text()
    rows = {r[0]: r for r in claims_rows(text)}
    expected = f"{reduction_percent(wheel.cost_of_transport, pm.cost_of_transport):.1f}"
    assert rows["range of the c_et reduction over speed, 10 kg RWS, eta_neg 1 (Fig. 5)"][2].startswith(f"{expected} to {expected} %")
    assert rows["range of the c_et reduction over speed, 10 kg RWS, eta_neg 0 (Fig. 5)"][2] == "not computed"
    assert "at every axis value of every study." in text


def test_one_solver_structure_solves_each_speed_as_its_own_configuration(point_mass_gait):
    """Two speeds share one built hybrid solver (one structure); each result carries the configuration it
    was solved for, and its gait moves at that speed (a result once took the first solve's configuration,
    and the store filed every speed of a sweep under the first one's key)."""
    first = hybrid_study(_study(), N_H).cases[0].config
    for speed in (SPEED, 0.2):
        config = first.replace(speed=speed)
        result = solve_hybrid(config, point_mass_gait)
        assert result.success and result.config.key() == config.key()
        assert result.speed == pytest.approx(speed, abs=1e-6)


def test_refine_pass_runs_on_dask_and_its_points_reach_the_client_store(tmp_path):
    """The refine pass's tasks on a Dask LocalCluster (fake solves): each hybrid point is refined on a worker
    from the contact-implicit optimum it reads through the client, and comes back into the client's store."""
    import distributed

    import _fake_solve as fake

    pm, wheel = (ProblemConfig(N=fake.N, robot=r, added_mass=10.0, speed=0.2) for r in ("point-mass", "wheel"))
    study = Study("fig5", "speed", (0.2, 0.25), (Case("10 kg point mass", pm), Case("10 kg RWS", wheel, "10 kg point mass")))
    store = ResultStore(tmp_path / "store")
    for c in study.cases:
        for v in study.values:
            store.put(fake.make_result(study.config(c, v)))
    groups, task = refine_pass_tasks(rule_pairs([study]), 4)
    # dashboard on a free port: another run's dashboard on 8787 would warn, and warnings are errors here
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=":0") as cluster:
        report = run_chains(groups, store, solve=fake.fake_solve, solve_chain=task, scheduler=cluster.scheduler_address,
                            progress=False, skip_stored=False)
    assert report.errors == [] and report.n_solved == 4
    hybrid = hybrid_study(study, 4)
    for c, hc in zip(study.cases, hybrid.cases, strict=True):
        for v in study.values:
            source = study.config(c, v)
            seed = store.record(hybrid.config(hc, v))["attempts"][0]["seed"]
            assert seed == f"refined:trapezoid:{source.key()}:{store.record(source)['gait_sha256'][:12]}"
    assert store.check().ok and store.check().n_points == 8


class Trapped(Counting):
    """A hybrid solve whose start from the interior ends in a local optimum 20 % dearer (made so), and
    whose feasible start (small barrier) is the real solve."""

    def __call__(self, config, seed=None, feasible=False):
        result = super().__call__(config, seed, feasible)
        if feasible or not result.success:
            return result
        return dataclasses.replace(result, cost_of_transport=1.2 * result.cost_of_transport)


def test_a_wheel_still_above_its_point_mass_is_solved_from_the_idle_wheel_gait_as_a_feasible_start(tmp_path, refined_store):
    """When the re-solve from the point mass's hybrid optimum ends above it again, the same gait is solved
    once more as a feasible start; that solve ends no dearer than the point mass (the bound it is)."""
    store, _, _ = refined_store
    hybrid = hybrid_study(_study(), N_H)
    pm_config, wheel_config = (hybrid.config(c, SPEED) for c in hybrid.cases)
    copy = _copy(store, tmp_path / "store")
    pm, wheel = copy.get(pm_config), copy.get(wheel_config)
    dear = dataclasses.replace(wheel, cost_of_transport=1.3 * pm.cost_of_transport)
    attempts = copy.record(wheel_config)["attempts"]
    copy.put(dear, attempts=[*attempts[:-1], attempt_record(dear, seed=attempts[-1]["seed"])])
    solve = Trapped()
    _run(copy, solve)
    seeds = [a["seed"] for a in copy.record(wheel_config)["attempts"]]
    assert seeds[-2:] == [f"idle-wheel:{pm_config.key()}", f"feasible:{pm_config.key()}"]
    fixed = copy.get(wheel_config)
    assert fixed.success and fixed.cost_of_transport <= pm.cost_of_transport * (1 + 1e-5)
    assert ordering_violations(copy, [hybrid]) == []


def test_a_hybrid_solve_that_does_not_converge_is_recorded_as_such_and_never_counted(tmp_path):
    """Fake solves that fail above v* 0.22: the hybrid points there are stored as not converged with the
    solver's status, read back as infeasible, and the column counts only the converged speed."""
    from functools import partial

    from ernie_rws.studies.storage.readback import INFEASIBLE

    import _fake_solve as fake

    pm, wheel = (ProblemConfig(N=fake.N, robot=r, added_mass=10.0, speed=0.2) for r in ("point-mass", "wheel"))
    study = Study("fig5", "speed", (0.2, 0.25), (Case("10 kg point mass", pm), Case("10 kg RWS", wheel, "10 kg point mass")))
    store = ResultStore(tmp_path / "store")
    for c in study.cases:
        for v in study.values:
            store.put(fake.make_result(study.config(c, v)))
    groups, task = refine_pass_tasks(rule_pairs([study]), 4)
    with cf.ThreadPoolExecutor(1) as pool:
        run_chains(groups, store, solve=partial(fake.fake_solve, fail_above=0.22), solve_chain=task, executor=pool,
                   progress=False, skip_stored=False, raise_on_error=False)
    hybrid = hybrid_study(study, 4)
    for c in hybrid.cases:
        record = store.record(hybrid.config(c, 0.25))
        assert record["success"] is False and record["status"] == fake.INFEASIBLE_STATUS and store.get(hybrid.config(c, 0.25)) is None
    assert [p.state for p in study_points(store, hybrid)["10 kg RWS"]] == ["solved", INFEASIBLE]
    (row,) = [c for c in hybrid_claims(store, [hybrid]) if "eta_neg 1 (Fig. 5)" in c.claim]
    assert row.measured.endswith("over v* 0.2-0.2 (1 of 2 points); infeasible at v* 0.25"), row.measured


def test_the_hybrid_census_refines_each_stored_optimum_with_the_real_solver_and_resumes(tmp_path, point_mass_gait, wheel_gait):
    """refine_search on real optima: the point mass's hybrid search gets its own optimum and the wheel's with the
    wheel dropped, both converge to physically consistent gaits that reload from the store, and a re-run solves
    nothing."""
    from ernie_rws.solve import hybrid_config
    from ernie_rws.studies.optima import search_summary
    from ernie_rws.studies.refinement import refine_search

    store = ResultStore(tmp_path / "store")
    for gait in (point_mass_gait, wheel_gait):
        store.put_search(gait, 0, {"label": "built-in", "params": {}})
    solve = Counting()
    pm, wheel = point_mass_gait.config, wheel_gait.config
    target = hybrid_config(pm, N_H)
    assert refine_search(store, [pm], N_H, cross=[wheel], solve=solve) == {target.key(): 2}
    assert [seed for _, seed in solve.calls] == [pm.key(), wheel.key()]
    for index in (0, 1):
        result = store.search_result(target, index)
        assert result.success and result.config.key() == target.key() and "wheel" not in result.coordinate_names
        assert result.max_constraint_violation < 1e-6
    summary = search_summary(store, target)
    assert summary.n_converged == 2 and 1 <= summary.n_optima <= 2
    assert refine_search(store, [pm], N_H, cross=[wheel], solve=solve) == {target.key(): 0} and len(solve.calls) == 2


@pytest.mark.slow  # two hybrid solves at 2 N_h on CasADi's virtual machine: about 20 s alone, 50 s on shared cores
def test_hybrid_grid_pass_solves_each_point_at_twice_the_intervals_from_its_optimum(refined_store, tmp_path):
    """The hybrid-grid pass re-solves each refined point on 2 N_h intervals from its N_h optimum, under the key
    of a finer grid of the same problem: the grade's grid check finds it as the point's finer grid."""
    source, _, _ = refined_store
    store = ResultStore(shutil.copytree(source.root, tmp_path / "store"))  # the module's store stays as it is
    plan = Plan([_study()], [], [], (), quick=False, parts=frozenset({"refine", "hybrid-grid"}), refine=N_H)
    assert [s.name for s in plan.hybrid_grid_studies()] == ["fig5"]
    solve = Counting()
    with cf.ThreadPoolExecutor(1) as pool:
        report = run_hybrid_grid_pass(plan, store, {"solve": solve, "executor": pool, "progress": False,
                                                    "raise_on_error": False})
    assert not report.errors, report.errors
    coarse, fine = plan.hybrid_studies()[0], hybrid_study(plan.hybrid_studies()[0], 2 * N_H)
    coarse_keys = {coarse.config(c, SPEED).key() for c in coarse.cases}
    assert {seed for _, seed in solve.calls} <= coarse_keys | {fine.config(c, SPEED).key() for c in fine.cases}
    write_dataset(tmp_path / "data", rows_from_store(store, "run", "code"), command="test", commit="-", date="-",
                  sources={"run": "store"})
    data = DatasetStore(load_dataset(tmp_path / "data"))
    grader = Grader(data)
    for c, f in zip(coarse.cases, fine.cases, strict=True):
        result = store.get(fine.config(f, SPEED))
        assert result is not None and result.success and result.config.N == 2 * N_H
        assert grader.finer(data.point(coarse.config(c, SPEED))).key == fine.config(f, SPEED).key()

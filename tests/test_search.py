"""The multi-start search: reproducible seeds, every result kept and resumed, local optima told apart."""

from __future__ import annotations

import dataclasses
import json
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from ernie_rws.cli import main
from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError, StoreError
from ernie_rws.model import model_of
from ernie_rws.studies.headline import headline_search_configs, run_headline_search
from ernie_rws.studies.optima import TRAJECTORY_TOLERANCE, cluster_optima, search_summary, trajectory_distance
from ernie_rws.studies.reporting.figures import plot_search_histograms, plot_wheel_strategies
from ernie_rws.studies.reporting.report import search_section, wheel_strategy_table
from ernie_rws.studies.search import run_search
from ernie_rws.studies.seed_labels import search_seeds
from ernie_rws.studies.storage.store import ResultStore
from ernie_rws.studies.strategy import IDLE, KICK, OTHER, REVERSED, wheel_strategy
from ernie_rws.transcription.seeds import pendulum_seed

CONFIG = ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18, N=20)
K = 3


class CountingSolve:
    """The optimiser, counting its calls (run in a thread pool, so the count is this process's)."""

    def __init__(self):
        self.calls = 0
        self._lock = threading.Lock()

    def __call__(self, config, seed=None):
        from ernie_rws.solve import solve_gait

        with self._lock:
            self.calls += 1
        return solve_gait(config, seed)


def _search(store, solve, **kw):
    with ThreadPoolExecutor(1) as pool:
        return run_search(CONFIG, K, store, executor=pool, solve=solve, progress=False, **kw)


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    """A K = 3 search of the N = 20 wheel at v* 0.18 into a fresh store, and the solve calls it made."""
    store = ResultStore(tmp_path_factory.mktemp("search"))
    solve = CountingSolve()
    run = _search(store, solve)
    return store, run, solve.calls


@pytest.fixture(scope="module")
def gait(searched):
    store, _, _ = searched
    return store.search_result(CONFIG, 0)


def test_seeds_are_reproducible_and_differ_across_rng_seeds():
    """The same (config, K, seed) gives identical seeds; another seed= gives other random seeds."""
    a, b, c = search_seeds(CONFIG, 5, 0), search_seeds(CONFIG, 5, 0), search_seeds(CONFIG, 5, 1)
    assert [s.params for s in a] == [s.params for s in b]
    assert all(np.array_equal(x.seed.q, y.seed.q) and np.array_equal(x.seed.u, y.seed.u) for x, y in zip(a, b))
    assert all(not np.array_equal(x.seed.q, y.seed.q) for x, y in zip(a[1:], c[1:]))
    assert {s.params["kind"] for s in a} == {"built-in", "pendulum", "wheel-kick"}
    json.dumps([s.record() for s in a])  # the parameters are JSON-able


def test_first_seed_is_the_unperturbed_pendulum_seed():
    """Seed 0 is pendulum_seed's output, bit for bit."""
    first = search_seeds(CONFIG, 2, 7)[0].seed
    built_in = pendulum_seed(CONFIG, model_of(CONFIG))
    assert all(np.array_equal(getattr(first, k), getattr(built_in, k)) for k in ("q", "v", "u", "lam"))
    assert first.h == built_in.h


def test_other_optima_come_first_and_leave_the_random_draws_alone(gait):
    """Other variants' optima follow the built-in seed; the j-th random seed does not depend on them."""
    plain, seeded = search_seeds(CONFIG, 4, 0), search_seeds(CONFIG, 5, 0, others=[gait])
    assert seeded[1].params["kind"] == "result" and seeded[1].params["source"] == CONFIG.key()
    assert [s.params for s in seeded[2:]] == [s.params for s in plain[1:]]


def test_bad_counts_are_refused_naming_the_field():
    """K = 0 is refused with a ConfigError naming K."""
    with pytest.raises(ConfigError, match="K=0"):
        search_seeds(CONFIG, 0)


def test_search_stores_every_seed(searched):
    """A K = 3 search solves 3 seeds and keeps all 3 results with their seeds' labels and parameters."""
    store, run, calls = searched
    records = store.search_records(CONFIG)
    assert calls == K and run.n_solved == K
    assert [r["index"] for r in records] == list(range(K))
    assert [r["seed"]["label"] for r in records] == [s.label for s in search_seeds(CONFIG, K)]
    assert all(store.search_result(CONFIG, r["index"]) is not None for r in records)


def test_search_resumes_without_solving(searched):
    """A re-run of a finished search solves nothing."""
    store, _, _ = searched
    solve = CountingSolve()
    run = _search(store, solve)
    assert solve.calls == 0 and run.n_done_before == K and run.n_solved == 0


def test_search_with_other_seeds_is_refused_on_resume(searched, gait):
    """Resuming with other seeds at stored indices raises StoreError rather than mixing two searches."""
    store, _, _ = searched
    with pytest.raises(StoreError, match="seed 1"):
        _search(store, CountingSolve(), others=[gait])


def test_summary_best_is_the_cheapest_stored_converged_result(searched):
    """search_summary's best c_et equals the minimum over the stored converged results, and the key's
    main gait is that result."""
    store, _, _ = searched
    summary = search_summary(store, CONFIG)
    costs = [r["cost_of_transport"] for r in store.search_records(CONFIG) if r["success"]]
    assert summary.n_seeds == K and summary.n_converged == len(costs) > 0
    assert summary.best_cost == pytest.approx(min(costs), rel=1e-12)
    assert summary.spread[0] == summary.best_cost and summary.spread[2] == pytest.approx(max(costs))
    assert store.get(CONFIG).cost_of_transport == pytest.approx(min(costs), rel=1e-12)
    assert sum(o.count for o in summary.optima) == summary.n_converged


def _perturbed(result, dq: float, cost_factor: float):
    q = result.q.copy()
    for name in ("left_knee", "right_hip"):
        q[:, result.coordinate_names.index(name)] += dq
    return dataclasses.replace(result, q=q, cost_of_transport=result.cost_of_transport * cost_factor)


def test_clustering_merges_one_optimum_and_separates_others(gait):
    """Copies within solver noise are one optimum; a 0.1 rad shift or a 1 % cost change is another."""
    near = _perturbed(gait, 1e-4, 1 + 1e-5)
    shifted = _perturbed(gait, 0.1, 1.0)  # same cost, other joint paths
    dearer = _perturbed(gait, 0.0, 1.01)  # same paths, other cost
    assert trajectory_distance(gait, near) < TRAJECTORY_TOLERANCE < trajectory_distance(gait, shifted)
    optima = cluster_optima([(0, gait), (1, near), (2, shifted), (3, dearer)])
    assert sorted(o.indices for o in optima) == sorted([(0, 1), (2,), (3,)])
    assert optima[-1].indices == (3,)  # cheapest first


def test_wheel_strategy_classifies_torque_shapes(gait):
    """A strong positive torque in the last 20 % of the step is a kick, a negative one a reversed kick; zero torque idles."""
    s = (gait.t - gait.t[0]) / (gait.t[-1] - gait.t[0])
    k = gait.actuator_names.index("wheel")

    def with_torque(u_w):
        u = gait.u.copy()
        u[:, k] = u_w
        return dataclasses.replace(gait, u=u)

    assert wheel_strategy(with_torque(np.exp(-((s - 0.9) / 0.05) ** 2) - 0.3 * np.exp(-((s - 0.4) / 0.1) ** 2))) == KICK
    assert wheel_strategy(with_torque(-np.exp(-((s - 0.9) / 0.05) ** 2))) == REVERSED
    assert wheel_strategy(with_torque(np.exp(-((s - 0.5) / 0.1) ** 2))) == OTHER  # mid-step, nothing late
    assert wheel_strategy(with_torque(np.zeros_like(s))) == IDLE


def test_headline_plan_and_section_of_an_empty_store(tmp_path):
    """The quick plan is 2 cases x 4 variants at N = 30; its section and histograms render without results."""
    plan = headline_search_configs(quick=True)
    assert len(plan) == 8 and {p.config.N for p in plan} == {30}
    assert len(headline_search_configs()) == 16
    text = search_section(ResultStore(tmp_path), quick=True)
    assert "### optimal" in text and "### v* 0.18" in text
    assert len([ax for ax in plot_search_histograms(ResultStore(tmp_path), quick=True).axes if ax.get_visible()]) == 2


def test_cli_refuses_zero_seeds_naming_the_option(tmp_path, capsys):
    """`ernie-rws search --seeds 0` exits with status 2 and a message naming --seeds."""
    assert main(["search", "--robot", "wheel", "--seeds", "0", "--store", str(tmp_path / "s")]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_search_on_a_process_pool_and_on_dask_stores_the_same_seeds(tmp_path):
    """run_search with the fake optimiser on a spawn pool and on a Dask LocalCluster keeps the same
    seeds with the same labels and statuses, and a re-run on either solves nothing."""
    import distributed

    import _fake_solve as fake
    config = dataclasses.replace(CONFIG, N=fake.N)
    pool = run_search(config, 3, tmp_path / "pool", workers=1, solve=fake.fake_solve, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        dask = run_search(config, 3, tmp_path / "dask", scheduler=cluster.scheduler_address, solve=fake.fake_solve,
                          progress=False)
        again = run_search(config, 3, tmp_path / "dask", scheduler=cluster.scheduler_address, solve=fake.fake_solve,
                           progress=False)
    assert pool.errors == dask.errors == () and pool.n_solved == dask.n_solved == 3 and again.n_solved == 0

    def seen(root):
        return [(r["index"], r["seed"]["label"], r["status"]) for r in ResultStore(root).search_records(config)]

    assert seen(tmp_path / "pool") == seen(tmp_path / "dask") and len(seen(tmp_path / "pool")) == 3


def test_headline_quick_plan_runs_and_its_section_and_figures_render(tmp_path):
    """The quick headline search (fake optimiser) stores 4 seeds per configuration, seeds each wheel from
    the variants before it, and its section, strategy table and figures show every case."""
    import _fake_solve as fake

    store = ResultStore(tmp_path)
    with ThreadPoolExecutor(1) as pool:
        runs = run_headline_search(store, quick=True, executor=pool, solve=fake.fake_solve, progress=False)
    assert [r.n_solved for r in runs] == [4] * 8
    full_regen = headline_search_configs(quick=True)[3].config
    kinds = [r["seed"]["params"]["kind"] for r in store.search_records(full_regen)]
    assert kinds == ["built-in", "idle-wheel", "result", "result"]  # point mass, eta_neg 0 and 0.5 before it
    text = search_section(store, quick=True)
    assert "| 10 kg point mass | 0.1" in text and "0.0 %" in text
    assert "| v* 0.18 |" in wheel_strategy_table(store, quick=True)
    assert len(plot_wheel_strategies(store, quick=True).axes) == 1  # quick mode: v* 0.18 only (no d_s/l 1.0)


def test_the_census_under_w_i_v_i_is_its_own_plan_and_runs_one_case_alone(tmp_path):
    """The headline plan optimised under w_i = v_i has the trapezoid plan's cases and variants with its own keys;
    a run of one case searches that case's four variants only, each wheel seeded from the variants before it,
    and the section reads them under that rule alone. A case label not in the plan is refused, naming it."""
    import _fake_solve as fake

    trapezoid, backward = headline_search_configs(quick=True), headline_search_configs(quick=True, rate_rule="backward-euler")
    assert [(a.case, a.label) for a in trapezoid] == [(b.case, b.label) for b in backward]
    assert {b.config.rate_rule for b in backward} == {"backward-euler"}
    assert not {a.config.key() for a in trapezoid} & {b.config.key() for b in backward}
    store = ResultStore(tmp_path)
    with ThreadPoolExecutor(1) as pool:
        runs = run_headline_search(store, quick=True, executor=pool, solve=fake.fake_solve, progress=False,
                                   rate_rule="backward-euler", cases=("optimal",), seeds=3)
    assert [r.key for r in runs] == [b.config.key() for b in backward if b.case == "optimal"]
    assert [r.n_solved for r in runs] == [3] * 4
    kinds = [r["seed"]["params"]["kind"] for r in store.search_records(backward[3].config)]
    assert kinds == ["built-in", "idle-wheel", "result"]  # the first 3 of its seeds: built-in, then the variants before it
    assert store.search_records(trapezoid[0].config) == []
    assert "| 10 kg point mass | 0.1" in search_section(store, quick=True, rate_rule="backward-euler")
    assert "| 10 kg point mass | - |" in search_section(store, quick=True)
    with pytest.raises(ConfigError, match="cases.*optimal"):
        run_headline_search(store, quick=True, solve=fake.fake_solve, progress=False, cases=("d_s/l 1.0",))


def test_store_check_finds_a_damaged_search_seed_and_repair_makes_it_solve_again(tmp_path):
    """A search seed's gait file altered after the fact is listed by check(); repair moves it aside and a
    re-run solves exactly that seed again."""
    import _fake_solve as fake

    config = dataclasses.replace(CONFIG, N=fake.N)
    store = ResultStore(tmp_path)
    with ThreadPoolExecutor(1) as pool:
        run_search(config, 3, store, executor=pool, solve=fake.fake_solve, progress=False)
        assert store.check().ok
        gait = store.search_dir(config) / "1.npz"
        gait.write_bytes(gait.read_bytes()[:-10])
        report = store.check()
        assert not report.ok and [name for name, _ in report.search_damaged] == [f"{config.key()}/1"]
        store.repair_damage(report)
        again = run_search(config, 3, store, executor=pool, solve=fake.fake_solve, progress=False)
    assert again.n_solved == 1 and store.check().ok

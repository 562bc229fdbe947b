"""Figures of the studies, the reproduction plan and the sweep/figures CLI, from synthetic stores.

The synthetic store holds a fake gait for every point of the quick studies with a known c_et: a
wheel of eta_neg r saves exactly REDUCTION[r] % against the point mass of its mass (a 1 kg wheel
SMALL_WHEEL_REDUCTION %), and the points in INFEASIBLE_POINTS are stored as infeasible.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ernie_rws.cli import build_parser, main
from ernie_rws.config import ProblemConfig
from ernie_rws.studies.paper import FIG6_SPEED, paper_studies
from ernie_rws.studies.reporting.figures import draw_figures, fig5, fig7
from ernie_rws.studies.reproduce import redraw_studies, reproduction_plan, unique_chains
from ernie_rws.studies.storage.readback import INFEASIBLE, SOLVED, fig6_result, kept_seed, study_points
from ernie_rws.studies.storage.store import ResultStore

import _fake_solve as fake

REDUCTION = {0.0: 2.0, 0.5: 6.0, 1.0: 10.0}  # [%] c_et saved by a wheel of >= 2.5 kg, by eta_neg
SMALL_WHEEL_REDUCTION = 1.0  # [%] by a 1 kg wheel
INFEASIBLE_STATUS = "Infeasible_Problem_Detected"
WHEEL = fake.COORDINATES.index("wheel")


def _pm_10kg_at_step_125(c: ProblemConfig) -> bool:
    return c.robot == "point-mass" and c.added_mass == 10.0 and c.step_length == 1.25 and c.ra_over_kt2 == 319.0


def _wheel_100_at_speed_024(c: ProblemConfig) -> bool:
    return c.has_wheel and c.eta_neg_wheel == 1.0 and c.added_mass == 10.0 and c.speed == 0.24


INFEASIBLE_POINTS = (_pm_10kg_at_step_125, _wheel_100_at_speed_024)


def wheel_reduction(config: ProblemConfig) -> float:
    """The synthetic reduction [%] of a wheel configuration; it scales with R_a / k_t^2."""
    red = SMALL_WHEEL_REDUCTION if config.added_mass < 2.5 else REDUCTION[config.eta_neg_wheel]
    return red * config.ra_over_kt2 / 319.0


def synthetic_cost(config: ProblemConfig) -> float:
    """c_et [-]: a bowl along speed or step length, rising with the added mass; a wheel saves
    :func:`wheel_reduction` % of the point mass's."""
    x = config.speed if config.speed is not None else (config.step_length if config.step_length is not None else 0.2)
    base = 0.08 + 0.05 * (x - 0.5) ** 2 + 1e-3 * config.added_mass
    return base * (1 - wheel_reduction(config) / 100) if config.has_wheel else base


def synthetic_result(config: ProblemConfig, wheel_rate_ratio: float = 0.5):
    """A fake gait of ``config`` with c_et = synthetic_cost and a peak wheel rate of
    ``wheel_rate_ratio`` times its limit."""
    result = fake.make_result(config, seed="synthetic")
    cost = synthetic_cost(config)
    result = replace(result, cost_of_transport=cost, cost_of_transport_smooth=cost)
    profile = np.sin(np.linspace(0.0, np.pi, config.N))
    result.v[:, WHEEL] = wheel_rate_ratio * config.wheel_rate_max * profile / profile.max()
    return result


def fill_store(store: ResultStore, configs, infeasible=INFEASIBLE_POINTS, saturate_small_wheel: bool = True) -> None:
    """Store every configuration: infeasible if a predicate of ``infeasible`` holds, else a
    synthetic gait (a wheel's kept from its second attempt, seeded 'wheel-kick:pendulum')."""
    for config in {c.key(): c for c in configs}.values():
        if any(pred(config) for pred in infeasible):
            store.put_infeasible(config, INFEASIBLE_STATUS, attempts=[
                {"seed": "built-in", "success": False, "status": INFEASIBLE_STATUS, "cost_of_transport": None}])
            continue
        ratio = 1.0 if (saturate_small_wheel and config.has_wheel and config.added_mass < 2.5) else 0.5
        result = synthetic_result(config, ratio)
        cost = result.cost_of_transport
        attempts = [{"seed": "built-in", "success": True, "status": "Solve_Succeeded", "cost_of_transport": cost * 1.05}]
        if config.has_wheel:
            attempts.append({"seed": "wheel-kick:pendulum", "success": True, "status": "Solve_Succeeded",
                             "cost_of_transport": cost})
        else:
            attempts[0]["cost_of_transport"] = cost
        store.put(result, attempts=attempts)


def plan_configs(quick: bool = True) -> list[ProblemConfig]:
    return [c for s in reproduction_plan(quick).runs() for chain in s.chains() for c in chain]


@pytest.fixture(scope="module")
def quick_store(tmp_path_factory) -> ResultStore:
    """A store holding every point of the quick reproduction (synthetic; two points infeasible)."""
    store = ResultStore(tmp_path_factory.mktemp("quick") / "store")
    fill_store(store, plan_configs(quick=True))
    return store


def _study(name: str):
    return next(s for s in paper_studies(quick=True) if s.name == name)


def _line(ax, gid: str):
    lines = [line for line in ax.get_lines() if line.get_gid() == gid]
    assert len(lines) == 1, f"expected one line {gid!r}, found {[line.get_gid() for line in ax.get_lines()]}"
    return lines[0]


# ----------------------------------------------------------------------------- figures


def test_figures_are_written_as_png_and_svg(quick_store, tmp_path):
    """draw_figures writes fig4 ... fig8 as a PNG and an SVG each from a full store."""
    paths = draw_figures(quick_store, tmp_path, paper_studies(quick=True))
    names = sorted(p.name for p in paths)
    assert names == sorted(f"fig{n}.{ext}" for n in (4, 5, 6, 7, 8) for ext in ("png", "svg"))
    for path in paths:
        head = path.read_bytes()[:64]
        assert head.startswith(b"\x89PNG") if path.suffix == ".png" else (b"<svg" in path.read_bytes()[:2000] or b"<?xml" in head)


def test_infeasible_points_are_not_plotted_as_costs(quick_store):
    """In Fig. 7 the point mass's infeasible d_s/l = 1.25 has no cost on its line, only an x marker."""
    study = _study("fig7")
    top, _ = fig7(quick_store, study).axes
    line = _line(top, "cost:10 kg point mass")
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    assert np.isnan(y[x == 1.25]).all()
    assert np.isfinite(y[x < 1.25]).all() and len(y[x < 1.25]) == 2
    marker = _line(top, "infeasible:10 kg point mass")
    assert list(marker.get_xdata()) == [1.25] and marker.get_marker() == "x"
    assert "infeasible (no converged gait)" in [t.get_text() for t in top.get_legend().get_texts()]
    wheel = _line(top, "cost:10 kg RWS, 100 % regeneration")  # the wheel converged there: its cost is drawn
    assert np.isfinite(np.asarray(wheel.get_ydata(), float)).all() and 1.25 in list(wheel.get_xdata())


def test_reduction_with_an_infeasible_side_is_not_plotted(quick_store):
    """Fig. 7's reductions at d_s/l = 1.25 (point mass infeasible) are gaps marked x, not numbers."""
    _, bottom = fig7(quick_store, _study("fig7")).axes
    for regen in (0, 50, 100):
        label = f"10 kg RWS, {regen} % regeneration"
        line = _line(bottom, f"reduction:{label}")
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        assert np.isnan(y[x == 1.25]).all() and np.isfinite(y[x < 1.25]).all()
        assert list(_line(bottom, f"infeasible:{label}").get_xdata()) == [1.25]


def test_plotted_reductions_equal_the_synthetic_savings(quick_store):
    """Fig. 5 plots 100 (c_pm - c_RWS) / c_pm: 2, 6 and 10 % for eta_neg 0, 0.5, 1; nothing at an infeasible point."""
    (ax,) = fig5(quick_store, _study("fig5")).axes
    for regen, expected in REDUCTION.items():
        line = _line(ax, f"reduction:10 kg RWS, {int(100 * regen)} % regeneration")
        y = np.asarray(line.get_ydata(), float)
        finite = y[np.isfinite(y)]
        assert np.allclose(finite, expected, atol=1e-9)
        assert len(finite) == (2 if regen == 1.0 else 3)  # the 100 % wheel is infeasible at v* = 0.24


def test_missing_points_are_left_out(tmp_path):
    """From a store holding two Fig. 5 points only, Figs. 5, 6 and 8 (which shares them) are drawn, 4 and 7 not."""
    study = _study("fig5")
    pm, wheel = study.cases[0], study.cases[3]
    store = ResultStore(tmp_path / "store")
    fill_store(store, [study.config(pm, FIG6_SPEED), study.config(wheel, FIG6_SPEED)])
    paths = draw_figures(store, tmp_path / "out", paper_studies(quick=True))
    assert sorted(p.stem for p in paths) == ["fig5", "fig5", "fig6", "fig6", "fig8", "fig8"]
    (ax,) = fig5(store, study).axes
    line = _line(ax, f"reduction:{wheel.label}")
    assert list(line.get_xdata()) == [FIG6_SPEED] and math.isclose(line.get_ydata()[0], 10.0)
    assert [line.get_gid() for line in ax.get_lines() if (line.get_gid() or "").startswith(("reduction:", "infeasible:"))] == \
        [f"reduction:{wheel.label}"]


def test_fig6_is_the_10kg_full_regeneration_wheel_at_the_fig6_speed(quick_store):
    """Fig. 6 draws the fig5 study's 10 kg, eta_neg 1 wheel gait at v* = 0.18."""
    result = fig6_result(quick_store, _study("fig5"))
    cfg = result.config
    assert (cfg.robot, cfg.added_mass, cfg.eta_neg_wheel, cfg.speed) == ("wheel", 10.0, 1.0, FIG6_SPEED)


def test_study_points_read_solved_infeasible_and_missing(quick_store, tmp_path):
    """A study point is solved (with its c_et), infeasible (no cost) or missing, as stored."""
    points = study_points(quick_store, _study("fig7"))["10 kg point mass"]
    assert [p.state for p in points] == [SOLVED, SOLVED, INFEASIBLE]
    assert points[2].cost is None and points[2].status == INFEASIBLE_STATUS
    assert math.isclose(points[0].cost, synthetic_cost(points[0].config))
    empty = study_points(ResultStore(tmp_path / "empty"), _study("fig7"))
    assert {p.state for pts in empty.values() for p in pts} == {"missing"}


def test_kept_seed_is_the_attempt_whose_cost_was_kept():
    """The winning seed is the converged attempt whose c_et equals the stored one, not the first or last."""
    record = {"success": True, "figures": {"cost_of_transport": 0.09},
              "attempts": [{"seed": "neighbour-before", "success": True, "cost_of_transport": 0.1},
                           {"seed": "wheel-kick:pendulum", "success": True, "cost_of_transport": 0.09},
                           {"seed": "wheel-kick-reversed:pendulum", "success": False, "cost_of_transport": None}]}
    assert kept_seed(record) == "wheel-kick:pendulum"


# ----------------------------------------------------------------------------- the plan


def test_unique_chains_cover_every_point_once_without_contained_chains():
    """The reproduction's chains hold every planned point, no chain lies inside another, longest first."""
    for quick in (True, False):
        configs = plan_configs(quick)
        chains = reproduction_plan(quick).chains()
        keys = [frozenset(c.key() for c in chain) for chain in chains]
        assert set().union(*keys) == {c.key() for c in configs}
        assert not any(a <= b for i, a in enumerate(keys) for j, b in enumerate(keys) if i != j)
        assert [len(c) for c in chains] == sorted((len(c) for c in chains), reverse=True)
    fig8_10kg = _study("fig8").chains()[-1]
    assert fig8_10kg[0].added_mass == 10.0 and all(
        frozenset(c.key() for c in fig8_10kg) != k for k in (frozenset(c.key() for c in ch) for ch in
                                                              unique_chains(reproduction_plan(True).studies)))


def test_redraw_studies_follow_the_store(quick_store, tmp_path):
    """``figures`` redraws a quick store with the quick grid and an empty or full store with the full one."""
    assert [s.values for s in redraw_studies(quick_store)] == [s.values for s in paper_studies(True)]
    assert [s.values for s in redraw_studies(ResultStore(tmp_path / "empty"))] == [s.values for s in paper_studies(False)]


# ----------------------------------------------------------------------------- CLI


SWEEP = ["sweep", "--axis", "speed", "--start", "0.14", "--stop", "0.22", "--num", "3", "--robot", "point-mass",
         "--wheel-mass", "10", "--no-progress"]


def test_sweep_resumes_from_a_full_store_and_prints_each_point(tmp_path, capsys):
    """A sweep whose points are all stored solves nothing, leaves the records as they were, and prints
    each axis value with its status and c_et (or infeasible)."""
    from ernie_rws.cli.sweep import sweep_study

    args = build_parser().parse_args(SWEEP + ["--store", str(tmp_path / "store")])
    study = sweep_study(args)
    assert study.values == (0.14, 0.18, 0.22)
    store = ResultStore(tmp_path / "store")
    fill_store(store, study.chains()[0], infeasible=(lambda c: c.speed == 0.22,))
    before = {p.name: p.read_text() for p in store.records_dir.glob("*.json")}
    assert main(SWEEP + ["--store", str(tmp_path / "store")]) == 0
    out = capsys.readouterr().out
    assert {p.name: p.read_text() for p in store.records_dir.glob("*.json")} == before
    rows = [line for line in out.splitlines() if line.startswith("| 0.")]
    assert len(rows) == 3
    assert f"{synthetic_cost(study.chains()[0][0]):.5f}" in rows[0] and "Solve_Succeeded" in rows[0]
    assert "infeasible" in rows[2] and INFEASIBLE_STATUS in rows[2]


def test_sweep_refuses_a_fixed_speed_along_the_speed_axis(tmp_path, capsys):
    """--speed with --axis speed is refused with a message naming --speed."""
    assert main(SWEEP + ["--store", str(tmp_path / "s"), "--speed", "0.2"]) == 2
    assert "--speed" in capsys.readouterr().err


def test_figures_cli_redraws_a_store_without_solving(quick_store, tmp_path, capsys):
    """``ernie-rws figures STORE --out DIR --report`` writes the ten figure files and the store's report with every
    section beyond the paper's claims (and their figures), without solving."""
    from ernie_rws.studies.reproduce import STORE_REPORT

    out = tmp_path / "figs"
    assert main(["figures", str(quick_store.root), "--out", str(out), "--report"]) == 0
    assert sorted(p.name for p in out.glob("fig*")) == sorted(f"fig{n}.{e}" for n in (4, 5, 6, 7, 8) for e in ("png", "svg"))
    text = (out / STORE_REPORT).read_text()
    for title in ("Claims", "Orderings that physics guarantees", "Why these numbers differ from the paper",
                  "Grid convergence", "Formulation variants", "The feasibility limit",
                  "Multi-start search of the headline configurations", "The paper's wheel strategy"):
        assert f"\n## {title}\n" in text, title
    for name in ("convergence", "search", "wheel_strategy", "limits"):
        assert (out / f"{name}.png").is_file() and (out / f"{name}.svg").is_file(), name


def test_figures_cli_refuses_a_missing_store(tmp_path, capsys):
    """A store folder that does not exist is an error naming it, and is not created."""
    assert main(["figures", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 2
    assert "nope" in capsys.readouterr().err and not (tmp_path / "nope").exists()

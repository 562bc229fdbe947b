"""Issue 37, item 4: the hybrid Fig. 7 by continuation chains along d_s/l both ways and a multi-start; its grading
(settled when the chains and the multi-start agree within 0.5 %) and its document, written from the chains folder's
files alone."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.result import load_gait
from ernie_rws.solve import solve_gait, solve_hybrid
from ernie_rws.studies import hybrid_chains as hc
from ernie_rws.studies.reporting import chains_report as cr

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "data" / "gaits" / "point_mass_10kg_optimal.npz"  # the N = 60 point-mass optimum (speed free)
COMMITTED = ROOT / "docs" / "reproduction" / "hybrid_chains"
COMMITTED_DOCUMENT = ROOT / "docs" / "reproduction" / cr.DOCUMENT
# a coarse grid: N 10 contact-implicit waypoints, N_h 6 hybrid intervals; the chain 0.55 -> 0.6 -> 0.55
COARSE = hc.ChainPlan(cases=hc.CASES[:1], start=0.55, ceiling=0.6, multistart_steps=(), seeds=1, N=10, intervals=6)


class Counting:
    """The test's optimisers on CasADi's virtual machine: the contact-implicit one from the committed fixture (or the
    given seed), the hybrid one from its seed; ``fail_at``: hybrid steps reported as not converged. Counts the calls."""

    def __init__(self, fail_at: tuple[float, ...] = ()):
        self.fixture = load_gait(FIXTURE)
        self.fail_at = fail_at
        self.calls = 0

    def source(self, config, seed=None):
        self.calls += 1
        return solve_gait(config, self.fixture if seed is None else seed, wait=False)

    def target(self, config, seed=None):
        self.calls += 1
        result = solve_hybrid(config, seed, wait=False)
        if any(abs(config.step_length - s) < 1e-9 for s in self.fail_at):
            return dataclasses.replace(result, success=False, status="Test_Failure")
        return result

    def solvers(self) -> hc.Solvers:
        return hc.Solvers(self.source, self.target)


@pytest.fixture(scope="module")
def vm():
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ERNIE_RWS_COMPILE", "0")  # no compiler processes in the fast tier
        yield


@pytest.fixture(scope="module")
def chain_folder(vm, tmp_path_factory):
    """The coarse two-point chain of the point mass, up and down, solved once into a folder."""
    root = tmp_path_factory.mktemp("chains")
    counting = Counting()
    hc.run_chains(COARSE, root, counting.solvers(), multistart=False)
    return root, counting.calls


def test_a_two_point_chain_converges_up_and_down_each_point_warm_from_its_neighbour(chain_folder):
    """The up-chain's first point is the refined contact-implicit optimum, its second is seeded by the first; the
    down-chain's point at 0.55 by the up-chain's top at 0.6; every point converged, and the two at 0.55 agree."""
    root, calls = chain_folder
    stores = hc.ChainStores(root)
    case = COARSE.cases[0]
    first, second = (stores.up.record(COARSE.target(case, s)) for s in (0.55, 0.6))
    down = stores.down.record(COARSE.target(case, 0.55))
    assert first["success"] and second["success"] and down["success"]
    assert first["attempts"][0]["seed"] == f"refined:{COARSE.source(case, 0.55).key()}"
    assert second["attempts"][0]["seed"] == f"up:{COARSE.target(case, 0.55).key()}"
    assert down["attempts"][0]["seed"] == f"down:{COARSE.target(case, 0.6).key()}"
    assert calls == 4  # the contact-implicit source, two up points, one down point
    assert stores.down.record(COARSE.target(case, 0.6)) is None  # the down-chain starts below the top
    verdict = cr.grade(cr.read_rows(cr.export(COARSE, stores, root / "out")), case.name, 0.55)
    assert verdict.up == pytest.approx(verdict.down, rel=hc.SETTLED_RTOL) and verdict.settled, verdict.reason


def test_a_re_run_solves_nothing(chain_folder):
    """Every attempt is stored: running the same plan again into the same folder calls no optimiser."""
    root, _ = chain_folder
    counting = Counting()
    hc.run_chains(COARSE, root, counting.solvers(), multistart=False)
    assert counting.calls == 0


def test_the_up_chain_ends_at_its_first_failure_and_the_down_chain_starts_below_the_last_converged_step(vm, tmp_path):
    """A failure at 0.6 ends the up-chain: the limit is 0.55, the failure is stored with its status, no point above
    it is tried, and the down-chain has no point (there is none below the limit on this plan)."""
    plan = dataclasses.replace(COARSE, ceiling=0.65)
    counting = Counting(fail_at=(0.6,))
    stores = hc.run_chains(plan, tmp_path, counting.solvers(), multistart=False)
    case = plan.cases[0]
    assert hc.chain_limit(plan, case, stores) == 0.55
    assert stores.up.status(plan.target(case, 0.6)) == "Test_Failure"
    assert not stores.up.has(plan.target(case, 0.65))
    rows = cr.read_rows(cr.export(plan, stores, tmp_path / "out"))
    end = cr.chain_end(rows, case.name)
    assert (end.limit, end.failed_at, end.status, end.down_tried) == (0.55, 0.6, "Test_Failure", 0)


# -- the grading, on synthetic rows ---------------------------------------------------------------------------
def _r(kind: str, cost: float | None, step: float = 1.0, case: str = "point-mass", index=None, status: str | None = None) -> dict:
    return {"case": case, "robot": "point-mass" if case == "point-mass" else "wheel", "eta_neg_wheel": 0.0, "step": step,
            "kind": kind, "index": index, "seed": "s", "success": cost is not None,
            "status": status or ("Solve_Succeeded" if cost is not None else "Infeasible_Problem_Detected"),
            "cost_of_transport": cost, "speed": 0.2 if cost is not None else None, "iterations": 10, "solve_time_s": 1.0,
            "key": "0" * 20, "gait_sha256": None}


def test_a_point_is_settled_when_its_chains_and_multi_start_agree_within_half_a_percent():
    """0.2000, 0.2009 and 0.2005 agree within 0.5 %: settled, the value the cheapest."""
    rows = [_r("up", 0.2009), _r("down", 0.2), _r("multistart", 0.2005, index=0), _r("multistart", None, index=1)]
    v = cr.grade(rows, "point-mass", 1.0)
    assert v.settled and v.reason == "" and v.value == 0.2 and v.kind == "down"
    assert (v.ms_converged, v.ms_tried) == (1, 2)


def test_a_point_whose_multi_start_finds_a_cheaper_optimum_is_not_settled_and_says_by_how_much():
    """The chains agree but the multi-start's best is 2 % cheaper: not settled, the reason names both and the gap;
    the value is the multi-start's."""
    rows = [_r("up", 0.2), _r("down", 0.2), _r("multistart", 0.196, index=3)]
    v = cr.grade(rows, "point-mass", 1.0)
    assert not v.settled and v.value == 0.196 and (v.kind, v.index) == ("multistart", 3)
    assert "2.04 % above multi-start" in v.reason


@pytest.mark.parametrize("rows, expected", [
    ([_r("up", 0.2), _r("down", None)], "the down-chain did not converge (Infeasible_Problem_Detected)"),
    ([_r("up", 0.2)], "no down-chain point (the up-chain's last converged step"),
    ([_r("up", 0.2), _r("down", 0.21)], "down 5.00 % above up"),
    ([_r("up", 0.2), _r("down", 0.2), _r("multistart", None, index=0, status="seed refused: double support")],
     "none of the multi-start's 1 refinements converged"),
    ([_r("down", None, status="Maximum_CpuTime_Exceeded")], "no up-chain point"),
])
def test_a_point_not_settled_names_why(rows, expected):
    """Only one chain converged, a chain missing, the chains apart, no multi-start refinement converged: each says so."""
    v = cr.grade(rows, "point-mass", 1.0)
    assert not v.settled and expected in v.reason


def test_nothing_converged_gives_no_value():
    """A point none of whose attempts converged has no value (a failure is never a number)."""
    v = cr.grade([_r("up", None), _r("down", None)], "point-mass", 1.0)
    assert v.value is None and not v.settled


def test_the_long_step_claim_is_read_at_the_longest_step_both_are_settled():
    """At 1.0 both are settled (the wheel 25 % cheaper): the claim holds there; at 1.1 the wheel is not settled."""
    rows = [_r(k, 0.2, 1.0) for k in ("up", "down")] + [_r(k, 0.15, 1.0, "wheel-1") for k in ("up", "down")]
    rows += [_r(k, 0.3, 1.1) for k in ("up", "down")] + [_r("up", 0.2, 1.1, "wheel-1"), _r("down", 0.25, 1.1, "wheel-1")]
    graded = cr.verdicts(rows)
    assert cr.longest_settled(graded, "wheel-1") == 1.0
    (sentence,) = cr.claim_sentences(graded, ["wheel-1"])
    assert "is 1.00" in sentence and "25.0 % less" in sentence and "holds there" in sentence
    rows.append(_r("up", 0.4, 1.2, "wheel-1"))  # the wheel alone at 1.2
    assert "at d_s/l 1.20: there the comparison is one of feasibility" in cr.claim_sentences(cr.verdicts(rows), ["wheel-1"])[1]
    rows[4:] = [_r(k, 0.19, 1.0, "wheel-1") for k in ("up", "down")]  # the wheel only 5 % cheaper at 1.0
    (sentence,) = cr.claim_sentences(cr.verdicts(rows[:2] + rows[4:]), ["wheel-1"])  # noqa: RUF005
    assert "does not hold there" in sentence


def test_a_wheel_above_its_point_mass_or_a_less_regenerating_wheel_is_named():
    """The point-mass gait with the wheel idling is a wheel gait, and regeneration only lowers the cost: a wheel value
    above either bound is listed with both values; one below them is not."""
    rows = [_r("up", 0.2), _r("up", 0.201, case="wheel-0"), _r("up", 0.1995, case="wheel-1")]
    (line,) = cr.ordering_breaks(cr.verdicts(rows))
    assert "0 % regeneration 0.2010 above 10 kg point mass 0.2000 (0.50 %)" in line
    rows[1] = _r("up", 0.199, case="wheel-0")
    (line,) = cr.ordering_breaks(cr.verdicts(rows))
    assert "100 % regeneration 0.1995 above 10 kg RWS, 0 % regeneration 0.1990" in line


# -- the document ---------------------------------------------------------------------------------------------
STAMP = cr.Stamp("ernie-rws chains --store S --out F", "0123456789ab", "2026-12-25 00:00 UTC")


def _folder(tmp_path: Path, rows: list[dict], walks: dict | None = None) -> Path:
    hc.write_rows(rows, tmp_path / cr.ATTEMPTS)
    cr.write_plan(COARSE, tmp_path)
    if walks is not None:
        cr.write_walks(tmp_path, walks)
    return tmp_path


def _small_rows() -> list[dict]:
    return [_r("up", 0.2), _r("down", 0.2001), _r("up", 0.18, case="wheel-1"), _r("down", 0.1801, case="wheel-1"),
            _r("up", 0.3, 1.05), _r("up", None, 1.1)]


def _walk(case: str, sim: float, plan: float = 0.2) -> dict:
    return {"case": case, "step": 1.0, "walked": True, "gait": "g.npz", "gait_sha256": "x", "half_steps": 30,
            "half_steps_walked": 30, "fell": False, "stop_reason": "done", "mean_speed": 0.2, "planned_speed": 0.2,
            "cost_of_transport_sim": sim, "cost_of_transport_plan_rate_v": None, "feedback_effort": 0.1,
            "cost_of_transport_plan": plan, "failure_mode": None}


def test_the_document_regenerates_identically_and_follows_a_changed_number(tmp_path):
    """Written twice from the same files the document is the same text; a c_et changed in attempts.csv changes it
    and appears in it; its first line names the command, the commit and the date."""
    walks = {"point-mass_1.00": _walk("point-mass", 0.206), "wheel-1_1.00": _walk("wheel-1", 0.2, 0.18)}
    folder = _folder(tmp_path, _small_rows(), walks)
    one = cr.write_document(folder, folder / "a.md", STAMP, figure=False).read_text()
    two = cr.write_document(folder, folder / "b.md", STAMP, figure=False).read_text()
    assert one == two
    assert one.splitlines()[0] == STAMP.line()
    assert "| 1.00 | 0.2000 | yes | 0.1800 | yes | 10.0 % |" in one
    assert "failed at 1.10 (Infeasible_Problem_Detected)" in one
    assert "3.0 % more than planned: within 5 %" in one and "11.1 % more than planned: outside 5 %" in one
    rows = _small_rows()
    rows[2] = _r("up", 0.17, case="wheel-1")
    _folder(tmp_path, rows)
    three = cr.write_document(folder, folder / "c.md", STAMP, figure=False).read_text()
    assert three != one and "0.1700" in three and "15.0 %" in three


def test_the_figure_is_written_beside_the_document(tmp_path):
    """With the figure on, a PNG beside the document, linked from it."""
    folder = _folder(tmp_path, _small_rows())
    text = cr.write_document(folder, folder / "doc.md", STAMP).read_text()
    assert (folder / cr.FIGURE).stat().st_size > 1000 and f"]({cr.FIGURE})" in text


def test_the_command_writes_the_document_from_a_folder_and_refuses_a_missing_store(tmp_path, capsys):
    """``ernie-rws chains --report-only --out F`` writes the document from F's files; without --store (or --report-only
    --out) the command stops with an error naming the option."""
    from ernie_rws.cli import main

    folder = _folder(tmp_path, _small_rows())
    assert main(["chains", "--report-only", "--out", str(folder), "--document", str(folder / "doc.md")]) == 0
    assert (folder / "doc.md").read_text().startswith("Written by `ernie-rws chains")
    assert main(["chains"]) == 2 and "--store" in capsys.readouterr().err


def test_bad_input_is_refused_naming_the_field():
    """An unknown robot, a folder without attempts.csv, a coarse step below the step: each a ConfigError naming it."""
    with pytest.raises(ConfigError, match="robots.*biped"):
        hc.chains_plan(robots=["biped"])
    with pytest.raises(ConfigError, match="attempts"):
        cr.read_rows(ROOT / "no-such-folder" / cr.ATTEMPTS)
    with pytest.raises(ConfigError, match="coarse"):
        hc.chains_plan(coarse_from=1.0, coarse_step=0.01)


def test_the_committed_document_is_written_from_the_committed_files():
    """docs/reproduction/hybrid_fig7.md is what the code writes from docs/reproduction/hybrid_chains (its stamp as
    its first line says), so no number in it was typed by hand."""
    if not COMMITTED_DOCUMENT.is_file():
        pytest.skip("the study's document is not committed yet")
    text = COMMITTED_DOCUMENT.read_text(encoding="utf-8")
    m = re.match(r"Written by `(.+)` at commit (.+) on (.+); do not edit by hand\.", text.splitlines()[0])
    assert m, text.splitlines()[0]
    regenerated = cr.document_text(cr.read_rows(COMMITTED / cr.ATTEMPTS), cr.read_walks(COMMITTED), cr.read_plan(COMMITTED),
                                   cr.Stamp(*m.groups()), cr.FIGURE)
    assert regenerated == text


def test_every_chosen_gait_is_committed_and_is_the_attempt_it_names():
    """Each point with a value has its gait file in the committed folder, and its SHA-256 is the chosen attempt's."""
    if not (COMMITTED / cr.ATTEMPTS).is_file():
        pytest.skip("the study's files are not committed yet")
    rows = cr.read_rows(COMMITTED / cr.ATTEMPTS)
    for v in cr.verdicts(rows).values():
        if v.value is None:
            continue
        chosen = next(r for r in rows if r["case"] == v.case and r["step"] == v.step and r["kind"] == v.kind and r["index"] == v.index)
        assert cr.sha256(cr.chosen_gait_path(COMMITTED, v.case, v.step)) == chosen["gait_sha256"]


@pytest.mark.slow  # the full-resolution grid (N 60, N_h 20), compiled: a contact-implicit solve and three hybrid ones
def test_a_short_chain_on_the_full_grid_converges_both_ways(tmp_path):
    """The point mass from 0.4 to 0.45 and back on the study's own grid: every point converged, seeded as planned."""
    plan = dataclasses.replace(hc.chains_plan(robots=["point-mass"]), ceiling=0.45, multistart_steps=())
    stores = hc.run_chains(plan, tmp_path, multistart=False)
    case = plan.cases[0]
    assert hc.chain_limit(plan, case, stores) == 0.45
    rows = cr.read_rows(cr.export(plan, stores, tmp_path / "out"))
    assert sorted((r["kind"], r["step"]) for r in rows if r["success"]) == [("down", 0.4), ("source", 0.4), ("up", 0.4), ("up", 0.45)]
    assert cr.chosen_gait_path(tmp_path / "out", case.name, 0.4).is_file()


def test_the_committed_walks_walked_the_committed_chosen_gaits():
    """Each walk in walks.json names the SHA-256 of the chosen gait file it walked, and that file is still the chosen one."""
    walks = cr.read_walks(COMMITTED)
    if not walks:
        pytest.skip("the study's walks are not committed yet")
    assert set(walks) == {cr.walk_name(c, s) for c, s in cr.WALKED}
    for w in walks.values():
        assert w["walked"] and w["gait_sha256"] == cr.sha256(cr.chosen_gait_path(COMMITTED, w["case"], w["step"]))

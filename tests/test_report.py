"""The reproduction report: its claims table, sensitivity table and counts, from synthetic stores;
and one real quick reproduction through the CLI."""

from __future__ import annotations

import re
import time

import pytest
from test_studies import REDUCTION, SMALL_WHEEL_REDUCTION, fill_store, plan_configs

from ernie_rws.cli import main
from ernie_rws.studies.paper import paper_studies
from ernie_rws.studies.reporting.claims import NOT_COMPUTED, all_points, claims, count_points, seed_wins, time_step_census
from ernie_rws.studies.reporting.figures import draw_figures
from ernie_rws.studies.reporting.report import time_step_section, write_report
from ernie_rws.studies.reproduce import reproduction_plan
from ernie_rws.studies.sensitivity import sensitivity_rows, sensitivity_studies, sensitivity_variants
from ernie_rws.studies.storage.store import ResultStore
from ernie_rws.studies.study import Case, Study

from _fake_solve import make_config, make_result

NUMBER = re.compile(r"-?\d+(\.\d+)?")
# the claims of Section III, each a row of the table (a substring of its first cell)
CLAIMS = ("at the optimal gait, eta_neg 1", "over speed, 10 kg RWS, eta_neg 1 ", "over speed, 10 kg RWS, eta_neg 0.5 ",
          "over speed, 10 kg RWS, eta_neg 0 ", "at the longest step", "at d_s/l 1.0,",
          "longest feasible normalized step, 10 kg point mass", "longest feasible normalized step, 10 kg RWS, 0 %",
          "longest feasible normalized step, 10 kg RWS, 50 %", "longest feasible normalized step, 10 kg RWS, 100 %",
          "over speed, 1 kg RWS vs 1 kg point mass", "over speed, 10 kg RWS vs 10 kg point mass",
          "1 kg RWS: peak |wheel rate|")


def claims_rows(report: str) -> list[list[str]]:
    """The rows (claim, paper, this toolkit [, this toolkit under the other rate rule]) of the report's claims table."""
    section = claims_section(report)
    rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| claim |")]
    return [[cell.strip().replace("\\|", "|") for cell in re.split(r"(?<!\\)\|", row)[1:-1]] for row in rows]


def claims_section(report: str) -> str:
    section = report[report.index("## Claims"):]
    return section[:section.index("\n## ", 1)]


def assert_every_claim_measured(report: str, allow_not_computed: bool = False, columns: int = 1, first: int = 0) -> None:
    """Every claim has one row; its ``columns`` measured cells from the ``first`` hold a number or 'infeasible'."""
    rows = claims_rows(report)
    for claim in CLAIMS:
        assert sum(claim in row[0] for row in rows) == 1, f"claim row {claim!r} missing or repeated"
    for claim, paper, *measured in rows:
        assert paper and all(measured), f"blank cell in row {claim!r}"
        for cell in measured[first:first + columns]:
            ok = NUMBER.match(cell) or cell.startswith("infeasible") or (allow_not_computed and cell.startswith(NOT_COMPUTED))
            assert ok, f"row {claim!r}: {cell!r} is neither a number nor 'infeasible'"


@pytest.fixture(scope="module")
def quick_store(tmp_path_factory) -> ResultStore:
    """Every point of the quick reproduction, synthetic (point mass infeasible at d_s/l 1.25, the
    10 kg eta_neg 1 wheel at v* 0.24)."""
    store = ResultStore(tmp_path_factory.mktemp("quick") / "store")
    fill_store(store, plan_configs(quick=True))
    return store


@pytest.fixture(scope="module")
def quick_report(quick_store, tmp_path_factory) -> str:
    plan = reproduction_plan(quick=True)
    studies, variants = plan.studies, plan.variants
    out = tmp_path_factory.mktemp("report")
    draw_figures(quick_store, out, studies)
    return write_report(quick_store, out, studies, variants, rule_studies=plan.rule_studies).read_text()


def test_every_claim_row_holds_a_number_or_infeasible(quick_report):
    """Each claim of Section III has one row, and its measured cell starts with a number or 'infeasible'."""
    assert_every_claim_measured(quick_report)


def test_claims_table_has_a_column_per_rate_rule(quick_report):
    """The claims table holds a column per rate rule; the headline studies repeated under w_i = v_i (the
    optimal gait, Fig. 5) give numbers there, the others say 'not computed'."""
    from ernie_rws.studies.reporting.report import RULE_COLUMNS

    header = claims_section(quick_report).splitlines()[2]
    assert all(label in header for label in RULE_COLUMNS.values())
    rows = {r[0]: r for r in claims_rows(quick_report)}
    for claim, row in rows.items():
        headline = "at the optimal gait" in claim or "(Fig. 5)" in claim
        assert bool(NUMBER.match(row[3])) == headline, (claim, row[3])
        assert headline or row[3].startswith(NOT_COMPUTED), (claim, row[3])


def test_report_links_each_figure(quick_report):
    """The report links fig4 ... fig8 as images, with their SVGs."""
    for n in (4, 5, 6, 7, 8):
        assert f"](fig{n}.png)" in quick_report and f"(fig{n}.svg)" in quick_report


def test_claimed_reductions_equal_the_synthetic_savings(quick_store):
    """Claims computed from known costs: 10 % at the optimal gait, 10/6/2 % over speed, 10 % at long
    steps, point mass feasible up to 1.0 (infeasible at 1.25), wheels to 1.25, 1 kg wheel saturated."""
    rows = {c.claim: c for c in claims(quick_store, paper_studies(quick=True))}

    def row(part):
        (match,) = [c for name, c in rows.items() if part in name]
        return match

    assert row("at the optimal gait").value == pytest.approx(REDUCTION[1.0])
    assert row("at the optimal gait").measured.startswith("10.0 %")
    assert row("over speed, 10 kg RWS, eta_neg 1 ").measured.startswith("10.0 to 10.0 % over v* 0.14-0.18 (2 of 3 points)")
    assert "infeasible at v* 0.24" in row("over speed, 10 kg RWS, eta_neg 1 ").measured
    assert row("eta_neg 0.5 (Fig. 5)").measured.startswith("6.0 to 6.0 %")
    assert row("eta_neg 0 (Fig. 5)").measured.startswith("2.0 to 2.0 % over v* 0.14-0.24 (3 of 3 points)")
    assert row("at the longest step").measured == "10.0 % at d_s/l 1.00"  # both converge up to 1.0 only
    assert row("at d_s/l 1.0,").value == pytest.approx(10.0)
    assert row("step, 10 kg point mass").measured == "1.00 (infeasible at 1.25)"
    assert row("step, 10 kg RWS, 100 %").value == 1.25
    assert row("1 kg RWS vs 1 kg").value == pytest.approx(SMALL_WHEEL_REDUCTION)
    assert row("10 kg RWS vs 10 kg").measured.startswith("10.0 % (mean over 1 of 2 speeds)")
    assert row("peak |wheel rate|").value == pytest.approx(1.0)
    assert row("peak |wheel rate|").measured.startswith("1.000: saturated (saturated at 2 of 2")


def test_claims_say_infeasible_where_nothing_converged(tmp_path):
    """With the optimal point mass and every Fig. 7 point mass infeasible, those rows say 'infeasible', never a number."""
    studies = paper_studies(quick=True)
    store = ResultStore(tmp_path / "store")
    fill_store(store, plan_configs(quick=True), infeasible=(
        lambda c: c.robot == "point-mass" and c.added_mass == 10.0 and (c.step_length is not None or c.speed is None),))
    rows = {c.claim: c for c in claims(store, studies)}
    (opt,) = [c for n, c in rows.items() if "at the optimal gait" in n]
    assert opt.measured.startswith("infeasible (point mass") and opt.value is None
    (pm,) = [c for n, c in rows.items() if "step, 10 kg point mass" in n]
    assert pm.measured == "infeasible (from d_s/l 0.40)"
    for name, c in rows.items():
        if "(Fig. 7)" in name and "RWS" in name and "longest" not in name:
            assert c.measured.startswith("infeasible"), name


def test_empty_store_gives_not_computed_never_a_blank(tmp_path):
    """A report from an empty store says 'not computed' in every claim row and draws no figure."""
    plan = reproduction_plan(quick=True)
    studies, variants = plan.studies, plan.variants
    store = ResultStore(tmp_path / "store")
    assert draw_figures(store, tmp_path, studies) == []
    text = write_report(store, tmp_path, studies, variants).read_text()
    rows = claims_rows(text)
    assert len(rows) >= len(CLAIMS) and all(r[2].startswith(NOT_COMPUTED) for r in rows)
    assert "fig4.png)" not in text and "not drawn" in text


def test_sensitivity_table_has_a_row_per_variant_with_its_own_numbers(tmp_path):
    """The full sensitivity: a default row and one per variant; the synthetic reduction scales with
    R_a / k_t^2, so the R_a / k_t^2 = 200 row shows 10 * 200 / 319 %."""
    studies = paper_studies(quick=True)
    variants = sensitivity_variants(quick=False, long_step=True)
    assert [(v.parameter, v.value) for v in variants] == [("ra_over_kt2", 200.0), ("ra_over_kt2", 350.0),
                                                         ("eta_pos", 1.25), ("clearance_scale", 1.0),
                                                         ("clearance_scale", 3.0)]
    store = ResultStore(tmp_path / "store")
    configs = [c for s in studies + sensitivity_studies(variants) for chain in s.chains() for c in chain]
    fill_store(store, configs)
    rows = sensitivity_rows(store, variants, studies)
    assert rows[0].label == "default" and len(rows) == 1 + len(variants)
    by_label = {r.label: r for r in rows}
    ra200 = by_label["R_a / k_t^2 = 200 W/(N m)^2"]
    assert ra200.optimal.percent == pytest.approx(10.0 * 200 / 319)
    assert ra200.long_step.percent == pytest.approx(10.0 * 200 / 319)
    assert by_label["eta_pos = 1.25"].parameters["eta_pos"] == 1.25
    text = write_report(store, tmp_path, studies, variants).read_text()
    table = text[text.index("## Sensitivity"):text.index("## Figures")]
    assert table.count("\n| ") == 2 + len(variants)  # header + default + variants
    assert f"{10.0 * 200 / 319:.1f} %" in table and f"{10.0 * 350 / 319:.1f} %" in table


def test_quick_sensitivity_recomputes_the_optimal_claim_once_per_parameter():
    """Quick mode: one variant per parameter, each with the optimal-gait study only (two chains)."""
    variants = sensitivity_variants(quick=True)
    assert sorted(v.parameter for v in variants) == ["clearance_scale", "eta_pos", "ra_over_kt2"]
    for v in variants:
        assert [s.name.split("[")[0] for s in v.studies] == ["optimal"]
        assert len(v.studies[0].chains()) == 2
        assert all(getattr(c, v.parameter) == v.value for chain in v.studies[0].chains() for c in chain)


def test_counts_add_up_attempts_and_retries(quick_store):
    """Unique points: every wheel point took 2 attempts (1 retry), every other 1; infeasible ones are counted apart."""
    plan = reproduction_plan(quick=True)
    studies, variants = plan.studies, plan.variants
    every = studies + sensitivity_studies(variants)
    points = {p.config.key(): p for p in all_points(quick_store, every)}.values()
    wheels = sum(p.config.has_wheel and p.solved for p in points)
    counts = count_points(list(points))
    assert (counts.points, counts.solved, counts.infeasible, counts.missing) == (46, 44, 2, 0)
    assert counts.retries == wheels and counts.attempts == counts.points + wheels
    assert seed_wins(quick_store, every) == {"wheel-kick": wheels}


def _ordering_section(report: str) -> str:
    section = report[report.index("## Orderings"):]
    return section[:section.index("\n## ", 1)]


QUICK_TIMEOUT = 5400  # [s] the quick reproduction (a hang guard)


@pytest.mark.slow
@pytest.mark.timeout(QUICK_TIMEOUT)
def test_quick_reproduction_reports_every_claim(tmp_path, capsys):
    """``ernie-rws reproduce --quick --workers 2`` solves for real and reports every claim with a number or
    'infeasible' under the paper's rate rule, and the headline claims under w_i = v_i; the refine pass
    leads the claims table with the hybrid column, whose headline reductions are numbers read from
    converged hybrid optima; the ten figure files are written; the orderings physics guarantees hold at
    every point. (That the passes give the same store with 1 worker and with 2 is shown on a smaller plan,
    ``test_workers_agree.py``.)"""
    from ernie_rws.solve import SUCCESS
    from ernie_rws.studies.reporting.report import HYBRID_COLUMN, PAPER_FORMULATION_COLUMN
    from ernie_rws.studies.reproduce import HYBRID_REPORT, STORE_REPORT
    from ernie_rws.studies.storage.readback import reduction_percent

    t0 = time.perf_counter()
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "two"), "--workers", "2", "--no-progress"]) == 0
    print(f"quick reproduction: {time.perf_counter() - t0:.0f} s with 2 workers")
    report = (tmp_path / "two" / STORE_REPORT).read_text()
    assert_every_claim_measured(report, first=1)  # the paper's formulation, after the hybrid column
    assert "## Claims" in capsys.readouterr().out
    header = next(line for line in claims_section(report).splitlines() if line.startswith("| claim |"))
    assert [c.strip() for c in header.split("|")[3:5]] == [HYBRID_COLUMN, PAPER_FORMULATION_COLUMN], header
    rows = claims_rows(report)
    headline = [r for r in rows if "at the optimal gait" in r[0] or "(Fig. 5)" in r[0]]
    assert len(headline) == 4 and all(NUMBER.match(r[2]) and NUMBER.match(r[4]) for r in headline), rows
    # the hybrid optimal-gait cell is the reduction of the two converged hybrid optima in the store
    store = ResultStore(tmp_path / "two" / "store")
    optimal = next(s for s in reproduction_plan(quick=True).hybrid_studies() if s.name == "optimal")
    pm, wheel = (store.get(optimal.config(optimal.case(label), 10.0)) for label in ("10 kg point mass", "10 kg RWS, 100 % regeneration"))
    for result in (pm, wheel):
        assert result.config.transcription == "hybrid" and result.success and result.status in SUCCESS
    cell = next(r[2] for r in rows if "at the optimal gait" in r[0])
    assert cell.startswith(f"{reduction_percent(wheel.cost_of_transport, pm.cost_of_transport):.1f} %"), cell
    assert (tmp_path / "two" / HYBRID_REPORT).is_file()
    assert _ordering_section(report).strip().endswith("at every axis value of every study."), _ordering_section(report)
    for n in (4, 5, 7, 8):
        assert (tmp_path / "two" / f"fig{n}.png").is_file() and (tmp_path / "two" / f"fig{n}.svg").is_file()
    # the run's dataset and the documents written from it: the same hybrid cell, graded, and --check passes
    documents = (tmp_path / "two" / "report.md").read_text()
    assert main(["report", str(tmp_path / "two" / "data"), "--check"]) == 0
    line = next(x for x in documents.splitlines() if x.startswith("| c_et reduction by a 10 kg RWS at the optimal gait"))
    assert line.split(" | ")[2].startswith(cell.split(" (")[0]) and line.split(" | ")[3], line


def test_why_section_states_the_headline_under_both_rules_and_what_reaches_the_papers_sizes(quick_store):
    """The findings quote the store's headline reductions (10 % in the synthetic store, under both rules),
    and say which settings reach the paper's 8 % at the optimal gait and its 20 % at d_s/l 1.0."""
    from ernie_rws.studies.reporting.findings import why_section

    plan = reproduction_plan(quick=True)
    text = why_section(quick_store, plan.studies, plan.rule_studies, plan.grids, quick=True,
                       variants=[("variant x", 21.0, 25.0), ("variant y", 3.0, None)])
    assert "saves 10.0 % at the optimal gait and 10.0 % at d_s/l 1.0" in text
    assert "optimised under w_i = v_i, the rates at which the backward-Euler dynamics move the joints, 10.0 % and -" in text
    assert ("Of the 4 settings computed, the default formulation, optimised under w_i = v_i, variant x reach the "
            "paper's 8 % at the optimal gait (largest: 21.0 %)") in text
    assert "variant x its 20 % at d_s/l 1.0 (largest: 25.0 %)" in text
    assert "longest feasible step on the Fig. 7 grid: d_s/l 1.00 (infeasible at 1.25)" in text


def test_time_step_census_lists_exactly_the_optima_on_h_max(tmp_path):
    """An optimum whose time step equals h_max is listed by study and axis value; one below its h_max is not."""
    store = ResultStore(tmp_path)
    # the fake gait's time step is 0.4 s / (N - 1) = 0.1 s
    study = Study("s", "speed", (0.2,), (Case("on the bound", make_config(h_max=0.1)),
                                          Case("below it", make_config(h_max=0.2, added_mass=5.0))))
    for case in study.cases:
        store.put(make_result(study.config(case, 0.2)))
    (census,) = time_step_census(store, [study])
    assert census.n_solved == 2 and census.on_bound == {0.2: ["on the bound"]}
    section = time_step_section(store, [study])
    assert "| s | 1 of 2 | v* 0.2: on the bound |" in section and "below it" not in section


def test_run_documents_from_a_store_pass_their_check(quick_store, tmp_path):
    """A run's store gives a dataset (every stored point, one row each) and report.md from it, whose check passes;
    the claims table leads with the hybrid column and grades every cell."""
    from ernie_rws.studies.reporting.dataset import load_dataset
    from ernie_rws.studies.reporting.documents import check_documents
    from ernie_rws.studies.reproduce import DATA_DIR, write_run_documents

    path = write_run_documents(quick_store, tmp_path)
    dataset = load_dataset(tmp_path / DATA_DIR)
    assert {p.key for p in dataset.points} == set(quick_store.keys())
    assert check_documents(tmp_path / DATA_DIR, tmp_path) == []
    header = next(x for x in path.read_text().splitlines() if x.startswith("| claim |"))
    assert [c.strip() for c in header.split("|")[3:5]][1] == "grade" and header.split("|")[3].strip().startswith("hybrid")
    # the gaits a claim reads are kept with the dataset (Fig. 6's, the 1 kg wheel's), and the claim is read from them
    from ernie_rws.studies.reporting.dataset import GAITS_DIR, DatasetStore
    from ernie_rws.studies.reporting.documents import gait_keys

    keys = gait_keys(DatasetStore(dataset))
    kept = {p.stem for p in (tmp_path / DATA_DIR / GAITS_DIR).glob("*.npz")}
    assert kept and kept == {k for k in keys if quick_store.get(k) is not None}
    saturation = next(x for x in path.read_text().splitlines() if x.startswith("| 1 kg RWS: peak"))
    cells = saturation.split(" | ")  # claim, paper, then (value, grade) per column: hybrid, trapezoid, w_i = v_i
    assert cells[4].startswith("1.000: saturated") and cells[5].startswith("not settled: "), cells  # synthetic: saturated
    assert cells[6] == "not computed" and cells[7].startswith("no data"), cells  # the quick plan: fig8 not under w_i = v_i
    assert (tmp_path / "fig6.png").is_file()

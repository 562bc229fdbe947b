"""The committed results dataset and the documents ``ernie-rws report`` writes from it (fast: no solve)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ernie_rws.cli import main
from ernie_rws.config import ProblemConfig
from ernie_rws.studies.convergence import time_step_bounds
from ernie_rws.studies.reporting.dataset import (
    COLUMNS,
    DatasetStore,
    load_dataset,
    point_row,
    points_text,
    rows_from_store,
    source_rows,
    write_dataset,
)
from ernie_rws.studies.reporting.documents import (
    README_BEGIN,
    README_END,
    check_documents,
    readme_block,
    replace_readme_block,
    write_documents,
)
from ernie_rws.studies.reporting.grades import SETTLED, Grader, Pair

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "reproduction"
DATA = DOCS / "data"


def test_committed_documents_are_what_the_dataset_writes():
    """The committed report (and the README's results block, once the README has the markers) are what the
    committed dataset writes."""
    assert main(["report", str(DATA), "--check", "--readme", str(ROOT / "README.md")]) == 0


def test_check_covers_a_readme_block(tmp_path):
    out = _copy(tmp_path)
    readme = tmp_path / "README.md"
    readme.write_text(f"# intro\n\n{README_BEGIN}\nstale\n{README_END}\n\ntail\n", encoding="utf-8")
    assert [p for p in check_documents(out / "data", out, readme) if p.startswith(f"{readme}:4:")]
    assert readme in write_documents(out / "data", out, readme, figures=False)
    assert check_documents(out / "data", out, readme) == []
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("# intro\n\n" + README_BEGIN) and text.endswith(README_END + "\n\ntail\n")


def test_committed_dataset_is_the_build_of_its_sources():
    """points.csv is what its manifest's sources give, row for row (and every row's configuration has its key)."""
    dataset = load_dataset(DATA)
    rows = [r for name, path in dataset.manifest["sources"].items() for r in source_rows(name, DATA / path, "")]
    assert points_text(rows) == (DATA / "points.csv").read_text(encoding="utf-8")
    assert len(dataset.points) == dataset.manifest["points"] > 0


def _copy(tmp_path: Path) -> Path:
    out = tmp_path / "reproduction"
    shutil.copytree(DATA, out / "data")
    shutil.copy(DOCS / "report.md", out / "report.md")
    return out


def test_check_names_the_file_and_line_of_a_changed_number(tmp_path):
    out = _copy(tmp_path)
    report = out / "report.md"
    lines = report.read_text(encoding="utf-8").splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if line.startswith("| c_et reduction by a 10 kg RWS at the optimal gait"))
    cell = lines[k].split(" | ")[2]  # the hybrid column's measured cell: "<x> % (...)"
    number = cell.split(" %")[0]
    changed = f"{float(number) + 0.1:.1f}"
    lines[k] = lines[k].replace(f"| {number} %", f"| {changed} %", 1)
    assert changed != number
    report.write_text("".join(lines), encoding="utf-8")
    problems = check_documents(out / "data", out)
    assert len(problems) == 1 and problems[0].startswith(f"{report}:{k + 1}:")
    assert main(["report", str(out / "data"), "--check"]) == 1


def test_check_fails_when_the_data_changes(tmp_path):
    out = _copy(tmp_path)
    points = out / "data" / "points.csv"
    text = points.read_text(encoding="utf-8")
    dataset = load_dataset(out / "data")
    store = DatasetStore(dataset)
    chosen = next(p for p in dataset.points if p.success and store.point(p.key) is p)
    old = repr(chosen.c_et)
    assert text.count(old) >= 1
    points.write_text(text.replace(old, repr(chosen.c_et * 1.5)), encoding="utf-8")
    problems = check_documents(out / "data", out)
    assert problems and problems[0].startswith(f"{out / 'report.md'}:")


def _record(config: ProblemConfig, cost: float, attempts: list[tuple[str, float]]) -> dict:
    return {"key": config.key(), "config": config.to_dict(), "status": "Solve_Succeeded", "success": True,
            "has_gait": True, "timestamp": "2026-01-01T00:00:00+00:00",
            "attempts": [{"seed": s, "success": True, "status": "Solve_Succeeded", "cost_of_transport": c,
                          "iterations": 10} for s, c in attempts],
            "figures": {"cost_of_transport": cost, "speed": 0.18, "step_length": 0.5, "h": 0.04, "iterations": 10,
                        "seed": attempts[0][0]}}


def _dataset(tmp_path: Path, fine_factor: float, search_factor: float = 1.0):
    """A point mass and a wheel at N = 60 (chain and search results) and at N = 120 (c_et x fine_factor)."""
    rows = []
    pairs = []
    for N, factor in ((60, 1.0), (120, fine_factor)):
        grid = time_step_bounds(N) | {"N": N}
        base, wheel = ProblemConfig(robot="point-mass", **grid), ProblemConfig(robot="wheel", **grid)
        for config, cost in ((base, 0.10), (wheel, 0.09)):
            c = cost * factor
            rows.append(point_row(_record(config, c, [("built-in", c), ("search:3", c * search_factor)]), "s", "code"))
        pairs.append(Pair(base, wheel))
    write_dataset(tmp_path, rows, command="test", commit="abc", date="2026-01-01", sources={"s": "nowhere"})
    return DatasetStore(load_dataset(tmp_path)), pairs[0]


def test_grade_settled_when_search_chain_and_finer_grid_agree(tmp_path):
    store, pair = _dataset(tmp_path, fine_factor=1.005)
    assert Grader(store).grade([pair]) == SETTLED


@pytest.mark.parametrize("fine, search, reason", [(1.02, 1.0, "moves 1 % or more on the finer grid (N 60 -> 120) (2 of 2"),
                                                  (1.0, 0.99, "multi-start best and chain differ by more than 0.5 % (2 of 2")])
def test_grade_names_what_is_not_settled(tmp_path, fine, search, reason):
    store, pair = _dataset(tmp_path, fine_factor=fine, search_factor=search)
    grade = Grader(store).grade([pair])
    assert grade.startswith("not settled: ") and reason in grade


def test_grade_flags_a_broken_ordering_and_missing_points(tmp_path):
    store, pair = _dataset(tmp_path, fine_factor=1.0)
    flipped = Pair(pair.wheel, pair.baseline)  # the point mass read as the "wheel": it costs more than the bound
    assert "an ordering physics guarantees is broken (1 of 1 pairs)" in Grader(store).grade([flipped])
    absent = Pair(ProblemConfig(robot="point-mass", added_mass=3.0))
    assert Grader(store).grade([absent]).startswith("no data")


def test_dataset_rows_round_trip(tmp_path):
    store, pair = _dataset(tmp_path, fine_factor=1.0)
    point = store.point(pair.wheel)
    assert point.c_et == 0.09 and point.config == pair.wheel and point.seed == "built-in"
    assert list(json.loads(json.dumps(COLUMNS))) == list(COLUMNS)
    assert store.record(pair.wheel)["figures"]["cost_of_transport"] == 0.09 and store.get(pair.wheel) is None


def test_readme_block_replaces_only_between_the_markers():
    dataset = load_dataset(DATA)
    block = readme_block(dataset, "docs/reproduction/data")
    assert block.startswith(README_BEGIN) and block.endswith(README_END) and "| grade |" in block.splitlines()[3]
    text = f"intro\n{README_BEGIN}\nold table\n{README_END}\ntail\n"
    assert replace_readme_block(text, block) == f"intro\n{block}\ntail\n"
    assert replace_readme_block("no markers\n", block) is None


def test_a_store_search_reaches_the_dataset_and_its_grade(tmp_path):
    """A store's point with a search of its own (as the hybrid census stores it): the cheapest seed is offered as
    the point's gait, the dataset's search columns hold it, and the grade compares it with the point's other
    attempts (a census seed counts as the search, not as the chain)."""
    import dataclasses

    from ernie_rws.studies.refinement import CENSUS_LABEL
    from ernie_rws.studies.reproduce import offer_search_best
    from ernie_rws.studies.storage.store import ResultStore

    from _fake_solve import make_config, make_result

    store = ResultStore(tmp_path / "store")
    config = make_config()
    chain = make_result(config, seed="built-in")
    store.put(chain)
    cheaper = dataclasses.replace(chain, cost_of_transport=chain.cost_of_transport * 0.98)
    for index, result in enumerate((dataclasses.replace(chain, cost_of_transport=chain.cost_of_transport * 1.1), cheaper)):
        store.put_search(result, index, {"label": f"{CENSUS_LABEL}:source:{index}", "params": {}})
    assert offer_search_best(store, config)
    assert store.get(config).cost_of_transport == cheaper.cost_of_transport
    write_dataset(tmp_path / "data", rows_from_store(store, "run", "code"), command="t", commit="-", date="-",
                  sources={"run": "store"})
    data = DatasetStore(load_dataset(tmp_path / "data"))
    point = data.point(config)
    assert (point.search_best, point.search_converged, point.search_seeds) == (cheaper.cost_of_transport, 2, 2)
    assert point.c_et == cheaper.cost_of_transport and point.code.startswith("0.")  # the record's own stamp
    assert "multi-start best and chain differ by more than 0.5 % (1 of 1 points)" in Grader(data).grade([Pair(config)])


def test_findings_are_chosen_by_the_data():
    """The rate-rule sentence says which rule books less work for the same gait: flipping the stored energies flips it."""
    from ernie_rws.studies.reporting.documents import claims_grid, dataset_columns, findings

    store = DatasetStore(load_dataset(DATA))
    columns = dataset_columns(store)
    _, _, cells = claims_grid(store, columns)
    optimal = next(s for s in columns[1].studies if s.name == "optimal")
    point = store.point(optimal.config(optimal.cases[0], optimal.values[0]))  # the point mass, trapezoid rule
    trap, other = point.by_rule["trapezoid"], point.by_rule["backward-euler"]
    assert any(f"books {'less' if trap < other else 'more'} work" in s and f"{trap:.4f}" in s
               for s in findings(store, columns, cells))
    point.by_rule.update({"trapezoid": other, "backward-euler": trap})
    assert any(f"books {'more' if trap < other else 'less'} work" in s and f"{other:.4f} under the trapezoid" in s
               for s in findings(store, columns, cells))

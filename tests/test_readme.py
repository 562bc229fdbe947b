"""The README is a user's guide: short, free of timings, UTC times and commit hashes, its links resolve, and
its answer table is the generated one (``ernie-rws report docs/reproduction/data --readme README.md``'s block)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DATA = ROOT / "docs" / "reproduction" / "data"


def leading_table(markdown: str) -> list[str]:
    """The rows of the first markdown table of ``markdown``."""
    lines = markdown.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return lines[start:end]


def between(text: str, begin: str, end: str) -> str:
    assert text.count(begin) == 1 and text.count(end) == 1, f"one {begin} and one {end}"
    return text.split(begin, 1)[1].split(end, 1)[0]


def test_the_readme_is_at_most_200_lines():
    assert len(README.splitlines()) <= 200


def test_no_timing_utc_time_or_commit_hash():
    """Nothing that dates: no clock time, no UTC, no commit hash, no measured duration."""
    assert not re.search(r"\b\d{1,2}:\d\d\b", README), "a clock time"
    assert "UTC" not in README
    assert not re.search(r"\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b", README), "a commit hash"
    outside = README.split("<!-- results:begin -->", 1)[0] + README.split("<!-- results:end -->", 1)[1]
    assert not re.search(r"\b\d+(\.\d+)?\s*(s|min|ms|seconds|minutes)\b", outside), "a duration"


def test_the_answer_table_is_the_generated_one():
    """Between the results markers stands exactly the block the committed dataset writes (its claims table first)."""
    from ernie_rws.studies.reporting.dataset import load_dataset
    from ernie_rws.studies.reporting.documents import readme_block

    block = readme_block(load_dataset(DATA), "docs/reproduction/data")
    assert "<!-- results:begin -->" + between(README, "<!-- results:begin -->", "<!-- results:end -->") + "<!-- results:end -->" == block
    assert leading_table(block)[0].startswith("| claim | paper | hybrid")


def test_the_layout_placeholder_is_there():
    between(README, "<!-- layout:begin -->", "<!-- layout:end -->")


def test_every_relative_link_resolves():
    """Every link and picture of the README that is not a URL names a file or folder of the repository."""
    targets = re.findall(r"\]\(([^)\s]+)\)", README)
    local = [t.split("#")[0] for t in targets if not re.match(r"[a-z]+://", t)]
    assert local, "the README links its files"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing


def test_the_readme_names_the_two_setup_commands_the_makefile_has():
    makefile = (ROOT / "Makefile").read_text()
    for target in ("demo", "test", "docs"):
        assert f"make {target}" in README
        assert re.search(rf"^{target}:", makefile, re.M), target

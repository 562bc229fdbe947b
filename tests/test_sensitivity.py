"""The formulation variants (issue 10, item 7): each changes exactly its own field, to a value other
than the default, and the table reports every variant beside the default."""

from __future__ import annotations

from ernie_rws.config import ProblemConfig
from ernie_rws.studies.paper import fig7, optimal_speed
from ernie_rws.studies.reporting.report import formulation_table
from ernie_rws.studies.sensitivity import FORMULATION, LONG_STEP_CHAIN, formulation_variants, sensitivity_variants
from ernie_rws.studies.storage.store import ResultStore


def _differences(a: ProblemConfig, b: ProblemConfig) -> set[str]:
    da, db = a.to_dict(), b.to_dict()
    return {k for k in da if da[k] != db[k]}


def test_formulation_variants_differ_from_the_default_in_exactly_their_field():
    """Every formulation variant's wheel case differs from the paper's default case in its field alone,
    set to a non-default value; a wheel-only variant keeps the default point mass as its baseline."""
    for quick in (False, True):
        defaults = {"optimal": optimal_speed(quick), "long-step": fig7(quick)}
        variants = formulation_variants(quick)
        assert variants
        for v in variants:
            assert getattr(ProblemConfig(), v.parameter) != v.value
            assert v.study("long-step") is None if quick else v.study("long-step").values == LONG_STEP_CHAIN
            for study in v.studies:
                default = defaults[study.name.split("[")[0]]
                for case in study.cases:
                    ref = default.case(case.label).config
                    expected = set() if (v.wheel_only and not case.config.has_wheel) else {v.parameter}
                    assert _differences(case.config, ref) == expected, (v.label, case.label)


def test_formulation_variants_cover_items_a_to_f_and_quick_is_a_subset_at_n30():
    """The full list has a labelled variant of each of (a)-(f), R_a/k_t^2 at 100, 200, 450, 600; quick is N = 30."""
    full = formulation_variants()
    assert {v.label[:3] for v in full} == {"(a)", "(b)", "(c)", "(d)", "(e)", "(f)"}
    assert sorted(v.value for v in full if v.parameter == "ra_over_kt2") == [100.0, 200.0, 450.0, 600.0]
    assert len(full) == len(FORMULATION)
    quick = formulation_variants(quick=True)
    assert {v.label for v in quick} < {v.label for v in full}
    assert all(c.config.N == 30 for v in quick for s in v.studies for c in s.cases)
    assert any(isinstance(v.value, str) for v in full)


def test_formulation_table_has_the_default_and_every_variant_even_from_an_empty_store(tmp_path):
    """From an empty store: one row for the default and one per variant, none solved."""
    variants = formulation_variants(quick=True)
    text = formulation_table(ResultStore(tmp_path), variants, [optimal_speed(True), fig7(True)])
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert len(rows) == 1 + len(variants)
    assert rows[0].startswith("| default |")
    assert all(v.label in text for v in variants)


def test_sensitivity_variants_keep_their_labels_and_numeric_values():
    """The existing sensitivity variants are unchanged: numeric values, labels ``name = value``."""
    labels = [v.label for v in sensitivity_variants(quick=True)]
    assert labels == ["R_a / k_t^2 = 200 W/(N m)^2", "eta_pos = 1.25", "clearance scale k = 3"]

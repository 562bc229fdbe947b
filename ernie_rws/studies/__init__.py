"""Studies: many gait problems solved into a results store, in parallel, resumably.

``store`` holds the results (one gait file and one record per problem, an index table);
``execution`` runs independent continuation chains on a local process pool or a Dask cluster;
``sweep`` and ``paper`` define the studies (cases along an axis) and the continuation;
``search`` runs a multi-start search of one configuration (``search_report``: the headline
plan, its section and figures); ``limits`` bisects for the longest feasible step and names the
binding constraints; ``convergence`` refines the grid; ``figures``, ``report``, ``sensitivity``
and ``findings`` read a store back as Figs. 4-8, the claims table, the sensitivity and formulation
tables and the findings; ``reproduce`` runs the lot. The names of every module but ``store`` and
``execution`` are imported on first use (they pull in matplotlib and the optimiser).
"""

from importlib import import_module

from ..files import atomic_write
from .execution import ChainError, RunReport, run_chains, seed_label, solve_chain
from .records import attempt_record
from .store import ResultStore

_LAZY = {
    "Case": ".sweep", "Study": ".sweep", "apply_axis": ".sweep", "continuation_chain": ".sweep",
    "paper_studies": ".paper",
    "draw_figures": ".figures", "study_points": ".figures", "study_reductions": ".figures",
    "Claim": ".report", "claims": ".report", "write_report": ".report",
    "Variant": ".sensitivity", "sensitivity_variants": ".sensitivity", "sensitivity_rows": ".sensitivity",
    "formulation_variants": ".sensitivity", "formulation_table": ".sensitivity",
    "feasibility_limit": ".limits", "binding_constraints": ".limits", "limits_plan": ".limits",
    "run_limits": ".limits", "limits_section": ".limits", "plot_limits": ".limits",
    "reproduce": ".reproduce",
    "search_seeds": ".search", "run_search": ".search", "search_summary": ".search",
    "headline_search_configs": ".search_report", "run_headline_search": ".search_report",
    "search_section": ".search_report", "plot_search_histograms": ".search_report",
    "plot_wheel_strategies": ".search_report", "wheel_strategy_table": ".search_report",
}

__all__ = ["ChainError", "ResultStore", "RunReport", "atomic_write", "attempt_record", "run_chains", "seed_label",  # noqa: PLE0604
           "solve_chain", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

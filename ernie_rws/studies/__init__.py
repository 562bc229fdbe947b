"""Studies: many gait problems solved into a results store, in parallel, resumably.

``store`` holds the results (one gait file and one record per problem, an index table);
``execution`` runs independent continuation chains on a local process pool or a Dask cluster;
``sweep`` and ``paper`` define the studies (cases along an axis) and the continuation;
``figures``, ``report`` and ``sensitivity`` read a store back as Figs. 4-8, the claims table and
the sensitivity table; ``limits`` bisects for the longest feasible step and names the binding
constraints; ``reproduce`` runs the lot. The names of the last six modules are imported on first
use (they pull in matplotlib and the optimiser).
"""

from importlib import import_module

from .execution import ChainError, RunReport, run_chains, seed_label, solve_chain
from .store import ResultStore, atomic_write, attempt_record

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
}

__all__ = ["ChainError", "ResultStore", "RunReport", "atomic_write", "attempt_record", "run_chains", "seed_label",  # noqa: PLE0604
           "solve_chain", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""Studies: many gait problems solved into a results store, in parallel, resumably.

``store`` holds the results (one gait file and one record per problem, an index table);
``execution`` runs independent continuation chains on a local process pool or a Dask cluster.
"""

from .execution import ChainError, RunReport, run_chains, seed_label, solve_chain
from .store import ResultStore, atomic_write, attempt_record

__all__ = ["ChainError", "ResultStore", "RunReport", "atomic_write", "attempt_record", "run_chains", "seed_label",
           "solve_chain"]

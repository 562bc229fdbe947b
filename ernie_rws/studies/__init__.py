"""Studies: many gait problems solved into a results store, in parallel, resumably; read back as the report.

The modules, each importing only those before it in this list (``python tools/check_structure.py``):

- files: ``markdown`` (tables, cell formats), ``records`` (a store's file names and record formats),
  ``integrity`` (check, repair), ``store`` (:class:`ResultStore`: points, index, searches);
- what is solved: ``study`` (Case, Study, the axes), ``paper`` (the paper's studies, case labels),
  ``seeds`` (wheel and search seeds, seed labels), ``continuation`` (chains, ``solve_best``),
  ``ordering`` (the ordering pass), ``workers`` (stamp check, pools), ``dask_worker``,
  ``execution`` (``run_chains`` on a pool or a Dask cluster), ``search`` (multi-start),
  ``optima`` (distinct local optima), ``headline`` (the searched configurations), ``strategy``
  (the wheel's torque profile), ``limits`` (feasibility bisection), ``binding`` (binding
  constraints), ``elastic`` (the phase-1 feasibility verdict), ``convergence`` (grid study),
  ``sensitivity`` (variants);
- what is read back: ``readback`` (points, reductions), ``figures``, ``claims`` (claims and counts
  as data), ``report`` (all the markdown), ``findings`` (the "why" sentences), ``reproduce``
  (the plan and its passes).
"""

from ..files import atomic_write
from .execution.runner import ChainError, RunReport, run_chains
from .seed_labels import SeedKind, seed_label
from .storage.records import attempt_record
from .storage.store import ResultStore

__all__ = ["ChainError", "ResultStore", "RunReport", "SeedKind", "atomic_write", "attempt_record", "run_chains",
           "seed_label"]

"""Solve: one gait problem on either transcription, with IPOPT through CasADi.

- :mod:`~ernie_rws.solve.solver`: the one solver (:func:`solve_gait`, :func:`build_solver`,
  :class:`GaitSolver`), and :func:`refine_gait`, the hybrid optimum nearest a gait;
- :mod:`~ernie_rws.solve.cache`: a solver's transcription and compiled library kept on disk and restored
  without building the graph;
- :mod:`~ernie_rws.solve.elastic`: the elastic (phase-1) feasibility problem of a configuration.
"""

from .cache import structure_key
from .solver import (
    STAGE_OPTIONS,
    SUCCESS,
    GaitSolver,
    Stage,
    build_solver,
    hybrid_config,
    refine_gait,
    solve_gait,
    solve_hybrid,
    source_double_support,
)

__all__ = ["STAGE_OPTIONS", "SUCCESS", "GaitSolver", "Stage", "build_solver", "hybrid_config", "refine_gait", "solve_gait",
           "solve_hybrid", "source_double_support", "structure_key"]

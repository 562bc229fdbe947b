"""The whole reproduction: every study of the paper and the sensitivity variants, solved into one
store with continuation, then the figures and the report.

Re-running :func:`reproduce` on the same folder resumes: the store skips every point it holds.
"""

from __future__ import annotations

from pathlib import Path

from ..config import ProblemConfig
from .execution import ChainError, run_chains
from .figures import draw_figures
from .paper import paper_studies
from .report import write_report
from .sensitivity import Variant, sensitivity_studies, sensitivity_variants
from .store import ResultStore
from .sweep import Study, baseline_chain, continuation_chain

STORE_DIR = "store"


def unique_chains(studies: list[Study]) -> list[list[ProblemConfig]]:
    """Every study's chains, without a chain whose points another chain holds (e.g. Fig. 8's 10 kg
    chains are Fig. 5's), longest first so that the longest work starts first."""
    chains = [chain for s in studies for chain in s.chains()]
    keys = [frozenset(c.key() for c in chain) for chain in chains]
    kept = []
    for i, chain in enumerate(chains):
        covered = any((keys[i] < keys[j]) or (keys[i] == keys[j] and j < i) for j in range(len(chains)) if j != i)
        if not covered:
            kept.append(chain)
    return sorted(kept, key=len, reverse=True)


def reproduction_plan(quick: bool = False) -> tuple[list[Study], list[Variant]]:
    """The paper's studies and the sensitivity variants of a (quick) reproduction."""
    return paper_studies(quick), sensitivity_variants(quick, long_step=not quick)


def redraw_studies(store: ResultStore | None = None) -> list[Study]:
    """The paper's studies of the grid (full or quick) of which ``store`` holds more points.

    The two grids differ in their configurations (quick mode also uses fewer waypoints), so a store
    from either kind of run is redrawn with its own; missing points are left out.
    """
    full, quick = paper_studies(False), paper_studies(True)
    if store is None:
        return full

    def held(studies: list[Study]) -> int:
        return sum(store.has(c) for s in studies for chain in s.chains() for c in chain)

    return quick if held(quick) > held(full) else full


def reproduce(out_dir: str | Path, workers: int | None = None, scheduler: str | None = None, quick: bool = False,
              progress: bool = True, solve=None) -> Path:
    """Run every study into ``out_dir/store``, draw the figures into ``out_dir`` and write
    ``out_dir/report.md``; returns the report's path.

    workers: local worker processes (default: one per CPU); scheduler: a Dask scheduler address
    instead; quick: the coarse grids (CI); solve: the optimiser (default ``solve_gait``).
    Raises :class:`ChainError` after writing the report if a chain raised (a bug or a dead worker);
    re-run to resume.
    """
    out_dir = Path(out_dir)
    studies, variants = reproduction_plan(quick)
    store = ResultStore(out_dir / STORE_DIR)
    chains = unique_chains(studies + sensitivity_studies(variants))
    run = run_chains(chains, store, solve=solve, solve_chain=continuation_chain, workers=workers, scheduler=scheduler,
                     progress=progress, raise_on_error=False)
    # second pass: a wheel point above its point-mass equivalent is re-solved from it (wheel idling)
    wheel_chains = [chain for chain in chains if chain[0].has_wheel]
    second = run_chains(wheel_chains, store, solve=solve, solve_chain=baseline_chain, workers=workers, scheduler=scheduler,
                        progress=progress, raise_on_error=False, skip_stored=False)
    run.errors += second.errors
    run.elapsed += second.elapsed
    draw_figures(store, out_dir, studies)
    path = write_report(store, out_dir, studies, variants, run=run)
    if run.errors:
        raise ChainError(run)
    return path


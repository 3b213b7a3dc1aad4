"""The benchmark of the paper's six algorithms: Table IV and its figures.

Layout: :mod:`.profiles` (budgets), :mod:`.cell` (train and test one algorithm
× seed, resumable), :mod:`.backends` (local process pool or Ray),
:mod:`.table` (Table IV), :mod:`.paper` (the paper's Table IV beside the
run's), :mod:`.outcomes` (exit, crash, missed exit and timeout shares per
seed), :mod:`.diagnostics` (where a cell's CAVs fail),
:mod:`.compare` (two runs paired by seed), :mod:`.figures`, :mod:`.report`,
:mod:`.cli`.
"""

from hierarchical_agents.benchmark.cli import main

__all__ = ["main"]

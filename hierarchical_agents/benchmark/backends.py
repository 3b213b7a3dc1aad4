"""Where the cells run: a local process pool, or Ray tasks (local or a cluster)."""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from hierarchical_agents.benchmark.cell import CellResult, CellSpec, run_cell

BACKENDS = ("local", "ray")


def default_workers() -> int:
    """Cores available to this process (one cell per core)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


PARENT_POLL_SECONDS = 1.0
"""How often a pool worker checks that the process that started it is alive."""


def _exit_with_parent(parent_pid: int) -> None:
    """Pool initializer: end this worker soon after its parent is gone.

    A killed benchmark (``kill``, an ended session) must not leave its cells
    training unseen: ``ProcessPoolExecutor`` workers outlive a parent that dies
    without shutting the pool down. Cells resume from their last checkpoint.
    """

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def cell_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` fresh ``spawn`` processes that die with this one."""
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_exit_with_parent,
        initargs=(os.getpid(),),
    )


def run_local(
    specs: Sequence[CellSpec], workers: int | None = None
) -> Iterator[CellResult]:
    """Run cells in a process pool sized to the cores; yield results as they end.

    Cells run in fresh ``spawn`` processes (torch and forked threads do not mix)
    that end when this process ends, however it ends (:func:`cell_pool`).
    With one worker they run in this process, one after the other.
    """
    workers = min(workers or default_workers(), len(specs))
    if workers <= 1:
        for spec in specs:
            yield run_cell(spec)
        return
    with cell_pool(workers) as pool:
        futures = [pool.submit(run_cell, spec) for spec in specs]
        for future in as_completed(futures):
            yield future.result()


def run_ray(
    specs: Sequence[CellSpec], address: str | None = None
) -> Iterator[CellResult]:
    """Run each cell as a Ray task (one CPU each); yield results as they end.

    Args:
        specs: The cells.
        address: A Ray cluster's address; None starts Ray on this machine.

    Raises:
        ValueError: If Ray is not installed (``pip install ".[distributed]"``).
    """
    try:
        import ray
    except ImportError as err:
        raise ValueError(
            "--backend ray needs Ray: pip install 'mixed-autonomy-grl[distributed]'"
        ) from err
    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    task = ray.remote(num_cpus=1)(run_cell)
    pending = [task.remote(spec) for spec in specs]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])


def runner(
    backend: str, workers: int | None, address: str | None
) -> Callable[[Sequence[CellSpec]], Iterator[CellResult]]:
    """The cell runner of a backend name.

    Raises:
        ValueError: For an unknown backend.
    """
    if backend == "local":
        return lambda specs: run_local(specs, workers)
    if backend == "ray":
        return lambda specs: run_ray(specs, address)
    raise ValueError(f"unknown backend {backend!r}; valid: {BACKENDS}")

"""Where a sweep's cells run: inline, on local processes, or on a Dask cluster.

:func:`executor` gives one interface to all three: ``run(evaluate, cells)`` yields ``(cell, metrics,
wall)`` as cells finish. A cluster is someone else's machine and can fail in ways a local pool cannot, so
its problems are errors naming the ``--scheduler`` option: an address Dask cannot parse, a scheduler that
does not answer within Dask's connect timeout, a cell that killed every worker it ran on, and cells left
waiting with no worker alive (the scheduler would keep them pending forever). A local worker that dies
costs its cells one more try on a fresh pool (:func:`pooled`).
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import astuple
from typing import TypeVar

from .errors import AbteError, Position

# What a sweep runs: an ordered, picklable dataclass record (the experiments' ``Cell``); this module only
# hands cells on, sorts them and names them, so it needs to know nothing of what one holds.
Cell = TypeVar("Cell")

NO_WORKER_DEADLINE = 60.0  # seconds a Dask sweep waits with cells to run and no worker alive, then fails
SCHEDULER = Position("--scheduler")  # where a cluster problem is reported: the option that named it
LOCAL = "local:"  # --scheduler local:N: a LocalCluster of N processes made for the run


def timed(evaluate: Callable[[Cell], dict], cell: Cell) -> tuple[Cell, dict, float]:
    start = time.perf_counter()
    metrics = evaluate(cell)
    return cell, metrics, time.perf_counter() - start


@contextmanager
def executor(workers: int = 1, scheduler: str | None = None, no_worker_deadline: float = NO_WORKER_DEADLINE):
    """A function ``run(evaluate, cells)`` yielding ``(cell, metrics, wall)`` as cells finish: inline for one
    worker, local processes for several, or the Dask cluster at ``scheduler``. On an error or an interrupt
    the cells not yet started are cancelled, so the sweep stops at once instead of finishing work whose
    results nobody will record."""
    if scheduler:
        with dask_executor(scheduler, no_worker_deadline) as run:
            yield run
    elif workers > 1:
        yield lambda ev, cells: pooled(ev, cells, workers)
    else:
        yield lambda ev, cells: (timed(ev, c) for c in cells)


def pooled(evaluate: Callable[[Cell], dict], cells, workers: int) -> Iterator[tuple[Cell, dict, float]]:
    """The cells on ``workers`` local processes, as they finish. A worker that dies (SIGKILL, the kernel's
    out-of-memory killer) breaks the whole pool and every cell not finished with it, the dead worker's and
    those merely queued: they run again on a fresh pool. Cells lost with that pool too run one at a time,
    each on a pool of its own, so that only a cell whose own worker dies again is blamed. Those are named
    in an error once every other cell is done (their rows are not written: the same command runs them again).

    lost = on_pool(cells); lost = on_pool(lost)
    for each cell of lost: on_pool([cell]) alone
    fail naming the cells lost alone
    """
    lost = yield from on_pool(evaluate, cells, workers)
    lost = yield from on_pool(evaluate, lost, workers)
    failed = []
    for cell in lost:
        failed += yield from on_pool(evaluate, [cell], 1)
    if failed:
        raise AbteError(f"{len(failed)} {'cell' if len(failed) == 1 else 'cells'} not run: the worker process "
                        f"running it died, on every try ({', '.join(map(label, failed))})", Position("--workers"),
                        "a worker killed by a signal or for lack of memory; the finished cells are in results.csv, "
                        "and the same command runs the others again")


def on_pool(evaluate: Callable[[Cell], dict], cells, workers: int):
    """Yield the results of ``cells`` on a fresh pool of ``workers`` processes; return the cells it lost."""
    lost = []
    if not cells:
        return lost
    with ProcessPoolExecutor(workers) as pool:
        try:
            futures = {pool.submit(timed, evaluate, c): c for c in cells}
            for future in as_completed(futures):
                try:
                    result = future.result()
                except BrokenProcessPool:
                    lost.append(futures[future])
                    continue
                yield result
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
    return sorted(lost)


@contextmanager
def dask_executor(scheduler: str, no_worker_deadline: float = NO_WORKER_DEADLINE):
    """Cells as Dask tasks. Keys name the cell (readable in the dashboard) plus a fresh token: a key is
    Dask's cache identity, and two sweeps of the same cell with other inputs must never share a result."""
    client = connect(scheduler)
    futures = []

    def run(ev, cells):
        token = uuid.uuid4().hex[:12]
        submitted = {client.submit(timed, ev, c, pure=False, key=f"cell-{label(c)}-{token}"): c for c in cells}
        futures.extend(submitted)
        return finished(client, submitted, no_worker_deadline)

    try:
        yield run
    finally:
        client.cancel([f for f in futures if not f.done()])
        client.close()


@contextmanager
def dask_client(scheduler: str):
    """A Dask client of ``scheduler``: the cluster at that address, or, for ``local:N``, a LocalCluster of
    N worker processes (one thread each) made here and closed on exit."""
    if scheduler.startswith(LOCAL):
        from dask.distributed import Client, LocalCluster

        workers = local_workers(scheduler)
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as made, \
                Client(made) as client:
            yield client
        return
    client = connect(scheduler)
    try:
        yield client
    finally:
        client.close()


def local_workers(scheduler: str) -> int:
    """N of ``local:N``, or an error naming the option."""
    count = scheduler[len(LOCAL):]
    if not count.isdigit() or not 1 <= int(count) <= 256:
        raise AbteError(f"'{scheduler}' is not a local cluster", SCHEDULER,
                        "write local:N with N worker processes from 1 to 256, e.g. local:2")
    return int(count)


def label(cell: Cell) -> str:
    """A cell as Dask's dashboard shows it, its fields in order: ``abte-12-3-1``."""
    return "-".join(map(str, astuple(cell)))


def connect(scheduler: str):
    """A Dask client of ``scheduler``, or an error naming the option: a malformed address, or no scheduler
    answering within Dask's connect timeout (``distributed.comm.timeouts.connect``, 30 s unless set)."""
    import dask
    from dask.distributed import Client

    check_address(scheduler)
    try:
        return Client(scheduler)
    except OSError:
        waited = dask.config.get("distributed.comm.timeouts.connect")
        raise AbteError(f"no Dask scheduler answers at {scheduler} (waited {waited})", SCHEDULER,
                        "start one with `dask scheduler`, or wait longer with "
                        "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=60s") from None


def check_address(scheduler: str) -> None:
    """Refuse an address Dask cannot parse before any client exists (a failed client's cleanup is noisy)."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    try:
        scheme, location = parse_address(scheduler)
        get_backend(scheme)
        port = None if scheme == "inproc" else parse_host_port(location)[1]
        if port is not None and not 1 <= port <= 65535:
            raise ValueError(f"port {port} is not between 1 and 65535")
    except (ValueError, TypeError) as err:
        raise AbteError(f"'{scheduler}' is not a Dask scheduler address: {err}", SCHEDULER,
                        "write tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786") from None


def finished(client, cells: Mapping, deadline: float) -> Iterator[tuple[Cell, dict, float]]:
    """The futures' results as they finish; an error once cells wait ``deadline`` seconds with no worker
    alive to run them (the scheduler would keep them pending forever).

    while futures pending:
        wait up to a poll interval for some to finish; yield their results
        if none finished and the scheduler has no worker: count the time alone, fail past the deadline
    """
    from dask.distributed import wait

    pending, alone_since, poll = set(cells), None, min(1.0, deadline / 4)
    while pending:
        try:
            done, pending = wait(pending, timeout=poll, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        yield from (outcome(f, cells[f]) for f in sorted(done, key=lambda f: cells[f]))
        if done or client.nthreads():
            alone_since = None
            continue
        alone_since = alone_since or time.monotonic()
        if time.monotonic() - alone_since >= deadline:
            raise AbteError(f"no Dask worker alive for {deadline:g} s, {len(pending)} cells still to run",
                            SCHEDULER, "start workers with `dask worker ADDRESS`; finished cells are kept "
                            "in results.csv, and the same command resumes")


def outcome(future, cell: Cell) -> tuple[Cell, dict, float]:
    from dask.distributed import KilledWorker

    try:
        return future.result()
    except KilledWorker:
        raise AbteError(f"cell {cell} killed every Dask worker that ran it", SCHEDULER,
                        "run it alone with `abte run` to see why; the other finished cells are kept") from None

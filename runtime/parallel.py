"""Where batches of runs execute: chunks of starts on the embedded pool of threads (the compiled loops
release the GIL) or on a Dask cluster, reassembled in order, with a progress bar on stderr.  Dask is
imported only when a cluster is asked for (the ``cluster`` extra)."""

from __future__ import annotations

import atexit
import os
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np


def show_progress(label: str, done: int, total: int, terminal: bool = True) -> None:
    """A progress bar on stderr: redrawn in place on a terminal, else a line of its own."""
    bar = "#" * int(30 * done / max(total, 1))
    if terminal:
        print(f"\r{label} [{bar:<30}] {done}/{total}", end="\n" if done >= total else "", file=sys.stderr,
              flush=True)
    else:
        print(f"{label} [{bar:<30}] {done}/{total}", file=sys.stderr, flush=True)


class Progress:
    """A progress bar over ``total`` items, shared by every batch of one job (or silent).  On a terminal
    it is redrawn as work finishes; into a file or pipe (a log) it writes a line each tenth of the way."""

    def __init__(self, label: str, total: int, show: bool | None = None):
        self.label, self.total, self.done = label, total, 0
        self.terminal = sys.stderr.isatty()
        self.show = self.terminal if show is None else bool(show)
        self._tenth = 0

    def __call__(self, count: int) -> None:
        self.done += count
        if not self.show:
            return
        tenth = 10 * self.done // max(self.total, 1)
        if self.terminal or tenth > self._tenth:
            self._tenth = tenth
            show_progress(self.label, self.done, self.total, self.terminal)


#: The scheduler used when none is named: the embedded thread pool, unless Dask's own environment variable
#: names a scheduler address (Dask's convention, as ``distributed.Client()`` reads it).
DASK_ADDRESS_VARIABLE = "DASK_SCHEDULER_ADDRESS"


def scheduler_name(scheduler: str | None) -> str:
    """Where work runs: "threads" (the embedded pool), "processes" (a local Dask cluster) or a scheduler address
    ("tcp://HOST:PORT"); None: $DASK_SCHEDULER_ADDRESS if set, else "threads"."""
    if scheduler is None:
        scheduler = os.environ.get(DASK_ADDRESS_VARIABLE) or "threads"
    if not isinstance(scheduler, str) or not (scheduler in ("threads", "processes") or "://" in scheduler):
        raise ValueError(f'scheduler: "threads", "processes" or a Dask scheduler address like tcp://HOST:8786, '
                         f"got {scheduler!r}")
    return scheduler


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ValueError('scheduler: running on a Dask cluster needs Dask; install it with '
                         'pip install "navservo[cluster]"') from None
    return distributed


class _Cluster:
    """A Dask client for a scheduler ("processes": a local cluster of ``workers`` one-thread processes,
    started once and kept for the session), or for an address."""

    clients: dict = {}

    @classmethod
    def client(cls, scheduler: str, workers: int):
        key = (scheduler, workers if scheduler == "processes" else 0)
        client = cls.clients.get(key)
        if client is not None and client.status == "running":
            return client
        distributed = _distributed()
        if scheduler == "processes":
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None)
            client = distributed.Client(cluster)
            atexit.register(cluster.close)
        else:
            client = distributed.Client(scheduler)
        atexit.register(client.close)            # registered last, so it closes first
        cls.clients[key] = client
        return client


def _chunks(n: int, parts: int) -> list[np.ndarray]:
    return [c for c in np.array_split(np.arange(n), max(1, min(n, parts))) if len(c)]


def run_chunks(inputs: np.ndarray, work: Callable[[np.ndarray], np.ndarray], width: int, workers: int = 2,
               on_done: Callable[[int], None] | None = None, scheduler: str | None = None) -> np.ndarray:
    """Rows (len(inputs), width) of ``work(rows)`` over chunks of the rows of ``inputs``, reassembled in order
    whatever finishes first (so the result is the same wherever it ran); ``on_done(count)`` follows the
    progress.  scheduler (``scheduler_name``): the embedded pool of ``workers`` threads (the compiled loops
    release the GIL), or a Dask cluster, where each chunk is a task (recomputed if its worker dies) that
    carries only its own rows, and results are gathered chunk by chunk as they finish."""
    return run_jobs([(inputs, work)], width, workers, on_done, scheduler)[0]


def run_jobs(jobs, width: int, workers: int = 2, on_done: Callable[[int], None] | None = None,
             scheduler: str | None = None) -> list[np.ndarray]:
    """``run_chunks`` for several (inputs, work) jobs at once: every chunk of every job is queued together,
    so no worker waits for the slowest chunk of one job before the next job starts."""
    workers = int(workers)
    if workers < 1:
        raise ValueError(f"workers: must be at least 1, got {workers}")
    scheduler = scheduler_name(scheduler)
    results = [np.empty((len(inputs), width)) for inputs, _ in jobs]
    if scheduler == "threads":
        tasks = [(j, idx) for j, (inputs, _) in enumerate(jobs) for idx in _chunks(len(inputs), 64 * workers)]
        with ThreadPoolExecutor(workers) as pool:
            for (j, idx), out in zip(tasks, pool.map(lambda task: jobs[task[0]][1](jobs[task[0]][0][task[1]]), tasks),
                                     strict=True):
                results[j][idx] = out
                if on_done:
                    on_done(len(idx))
        return results
    distributed = _distributed()
    client = _Cluster.client(scheduler, workers)
    try:
        cores = max(1, sum(client.nthreads().values()))
    except (AssertionError, OSError, distributed.comm.CommClosedError):  # its connection broke: connect afresh
        _Cluster.clients.pop((scheduler, workers if scheduler == "processes" else 0), None)
        client = _Cluster.client(scheduler, workers)
        cores = max(1, sum(client.nthreads().values()))
    futures = {}
    for j, (inputs, work) in enumerate(jobs):
        for idx in _chunks(len(inputs), max(8 * cores // len(jobs), 1, -(-len(inputs) // CHUNK_ROWS))):
            futures[client.submit(work, inputs[idx], retries=3, pure=False)] = (j, idx)
    # results come with the futures (as_completed gathers them on the client's own loop: a future's
    # result() called from this thread could wait on an event of another loop after a worker died)
    for future, out in distributed.as_completed(futures, with_results=True):
        j, idx = futures.pop(future)
        results[j][idx] = out
        future.release()
        if on_done:
            on_done(len(idx))
    return results


#: The most rows a Dask task carries: 10^6 starts make 100 tasks, and the client holds only their results.
CHUNK_ROWS = 10_000

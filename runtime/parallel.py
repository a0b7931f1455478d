"""Where batches of runs execute: chunks of starts on the embedded pool of threads (the compiled loops
release the GIL) or on a Dask cluster, reassembled in order, with a progress bar on stderr.  Dask is
imported only when a cluster is asked for (the ``cluster`` extra)."""

from __future__ import annotations

import atexit
import logging
import os
import shutil
import sys
from collections.abc import Callable
from concurrent.futures import CancelledError, ThreadPoolExecutor

import numpy as np

from ._checks import ParameterError


def show_progress(label: str, done: int, total: int, terminal: bool = True) -> None:
    """A progress bar on stderr: redrawn in place on a terminal, else a line of its own."""
    bar = "#" * int(30 * done / max(total, 1))
    if terminal:
        print(f"\r{label} [{bar:<30}] {done}/{total}", end="\n" if done >= total else "", file=sys.stderr,
              flush=True)
    else:
        print(f"{label} [{bar:<30}] {done}/{total}", file=sys.stderr, flush=True)


def interactive() -> bool:
    """Whether stderr is read as it is written, a terminal or a Jupyter notebook's cell (``show=None`` of
    Progress and Status: shown there, silent into a file, a pipe or a test's capture)."""
    return sys.stderr.isatty() or type(sys.stderr).__module__.startswith("ipykernel")


class Progress:
    """A progress bar over ``total`` items, shared by every batch of one job (or silent).  On a terminal
    or in a notebook it is redrawn as work finishes; into a file or pipe (a log) it writes a line each
    tenth of the way.  show: None (the default) for ``interactive()``."""

    def __init__(self, label: str, total: int, show: bool | None = None):
        self.label, self.total, self.done = label, total, 0
        self.terminal = interactive()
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


class Status:
    """What a long job of several steps is doing now, on stderr (or silent): on a terminal or in a notebook
    one line redrawn in place and erased by ``clear()`` (before the job prints its results), into a file or
    pipe a line per step.  show: None (the default) for ``interactive()``."""

    def __init__(self, label: str, show: bool | None = None):
        self.label, self.terminal = label, interactive()
        self.show = self.terminal if show is None else bool(show)

    def __call__(self, step: str) -> None:
        if not self.show:
            return
        text = f"{self.label}: {step} ..."
        if self.terminal:
            print(f"\r{text[:shutil.get_terminal_size().columns - 1]}\x1b[K", end="", file=sys.stderr, flush=True)
        else:
            print(text, file=sys.stderr, flush=True)

    def clear(self) -> None:
        if self.show and self.terminal:
            print("\r\x1b[K", end="", file=sys.stderr, flush=True)


#: The scheduler used when none is named: the embedded thread pool, unless Dask's own environment variable
#: names a scheduler address (Dask's convention, as ``distributed.Client()`` reads it).
DASK_ADDRESS_VARIABLE = "DASK_SCHEDULER_ADDRESS"


#: The protocols of a Dask scheduler's address, PROTOCOL://HOST:PORT ("inproc://..." is one in this process).
PROTOCOLS = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
#: Seconds to wait for a scheduler to answer, or to come back when its connection breaks (Dask's default: 30).
CONNECT_TIMEOUT = 5.0


class SchedulerError(ParameterError):
    """The scheduler named is no Dask address, cannot be reached, or was lost mid-run (``parameter``
    "scheduler", or where it was read from; the message starts with it)."""


def scheduler_name(scheduler: str | None) -> str:
    """Where work runs: "threads" (the embedded pool), "processes" (a local Dask cluster) or a scheduler address
    ("tcp://HOST:PORT", checked for its form only); None: $DASK_SCHEDULER_ADDRESS if set, else "threads"."""
    given = "scheduler"
    if scheduler is None:
        given = f"scheduler (from ${DASK_ADDRESS_VARIABLE})"
        scheduler = os.environ.get(DASK_ADDRESS_VARIABLE) or "threads"
    if isinstance(scheduler, str) and scheduler in ("threads", "processes"):
        return scheduler
    problem = _address_problem(scheduler) if isinstance(scheduler, str) and "://" in scheduler else ""
    if problem is None:
        return scheduler
    raise SchedulerError(given, f'"threads", "processes" or a Dask scheduler address like tcp://HOST:8786, '
                         f"got {scheduler!r}{problem and f' ({problem})'}")


def _address_problem(address: str) -> str | None:
    """What is wrong with the form of a Dask address PROTOCOL://HOST:PORT, or None."""
    from urllib.parse import urlsplit

    protocol, rest = address.split("://", 1)
    if protocol not in PROTOCOLS:
        return f"unknown protocol {protocol!r}; Dask's are {', '.join(PROTOCOLS)}"
    if protocol == "inproc":
        return None if rest else "no address after inproc://"
    try:
        parts = urlsplit(address)
        port = parts.port
    except ValueError as exc:               # an unclosed [ of an IPv6 host, a port that is no number
        return str(exc)
    if not parts.hostname:
        return "no host"
    if not port:
        return "no port (1 to 65535)"
    if parts.path or parts.query or parts.fragment:
        return "nothing may follow the port"
    return None


def _distributed():
    try:
        import distributed
    except ImportError:
        raise SchedulerError("scheduler", 'running on a Dask cluster needs Dask; install it with '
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
            try:
                client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
            except OSError:                          # refused, no such host, no answer: Dask times out on all
                raise SchedulerError("scheduler", f"could not connect to {scheduler} within {CONNECT_TIMEOUT:g} s "
                                     "(is a Dask scheduler running there?)") from None
            except ValueError as exc:                # an address Dask refuses that passed scheduler_name
                raise SchedulerError("scheduler", f"{scheduler}: {exc}") from None
        atexit.register(cls.forget, scheduler, workers)     # registered last, so it closes first
        cls.clients[key] = client
        return client

    @classmethod
    def forget(cls, scheduler: str, workers: int) -> None:
        """Drop and close the client of a scheduler (at exit, or when its connection broke), quietly: closing
        cancels any attempt to reconnect, which Dask would log with a traceback."""
        client = cls.clients.pop((scheduler, workers if scheduler == "processes" else 0), None)
        if client is None:
            return
        log = logging.getLogger("distributed.client")
        level = log.level
        log.setLevel(logging.CRITICAL)
        try:
            client.close(timeout=CONNECT_TIMEOUT)
        finally:
            log.setLevel(level)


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
    except (AssertionError, OSError):        # its connection broke (CommClosedError is an OSError): connect afresh
        _Cluster.forget(scheduler, workers)
        client = _Cluster.client(scheduler, workers)
        cores = max(1, sum(client.nthreads().values()))
    futures = {}
    for j, (inputs, work) in enumerate(jobs):
        for idx in _chunks(len(inputs), max(8 * cores // len(jobs), 1, -(-len(inputs) // CHUNK_ROWS))):
            futures[client.submit(work, inputs[idx], retries=3, pure=False)] = (j, idx)
    total = len(futures)
    # Dask's wait and as_completed await on the loop of the *current* client, maybe another one (a notebook's, a
    # test's) whose thread then races this client's connections and hangs: so this one is made current.
    try:
        with client.as_current():
            while futures:
                try:
                    done = distributed.wait(list(futures), timeout=WAIT_SECONDS, return_when="FIRST_COMPLETED").done
                except TimeoutError:                 # nothing finished yet: look again
                    continue
                finished = [f for f in done if f.status in ("finished", "error")]   # "lost": recomputed
                for future, out in zip(finished, client.gather(finished), strict=True):
                    j, idx = futures.pop(future)
                    results[j][idx] = out
                    future.release()
                    if on_done:
                        on_done(len(idx))
    except CancelledError:                       # the client cancels every future when it loses the scheduler
        pass
    except OSError:                              # a task's own OSError, or the connection broke while gathering
        if client.status == "running":
            raise
    if futures:
        _Cluster.forget(scheduler, workers)
        raise SchedulerError("scheduler", f"lost the connection to {scheduler} after {total - len(futures)} of "
                             f"{total} tasks; their results are discarded")
    return results


#: Seconds between looks at a Dask run's futures when none finishes (each look reads their state afresh).
WAIT_SECONDS = 1.0
#: The most rows a Dask task carries: 10^6 starts make 100 tasks, and the client holds only their results.
CHUNK_ROWS = 10_000

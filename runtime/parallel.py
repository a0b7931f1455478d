"""Where batches of runs execute: chunks of starts on a pool of threads (the compiled loops
release the GIL), reassembled in order, with a progress bar on stderr."""

from __future__ import annotations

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


def run_chunks(n: int, work: Callable[[np.ndarray], np.ndarray], width: int, workers: int = 2,
               on_done: Callable[[int], None] | None = None) -> np.ndarray:
    """Rows (n, width) from ``work(idx)`` over chunks of range(n) on ``workers`` threads, in
    order whatever finishes first; ``on_done(count)`` follows the progress."""
    workers = int(workers)
    if workers < 1:
        raise ValueError(f"workers: must be at least 1, got {workers}")
    res = np.empty((n, width))
    chunks = np.array_split(np.arange(n), max(1, min(n, 64 * workers)))
    with ThreadPoolExecutor(workers) as pool:
        for idx, out in pool.map(lambda idx: (idx, work(idx)), chunks):
            res[idx] = out
            if on_done:
                on_done(len(idx))
    return res

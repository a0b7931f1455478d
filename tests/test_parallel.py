"""parallel: progress on stderr (Progress, Status: shown when asked or when someone reads stderr as it is
written, a terminal or a notebook; silent into a log or a test's capture unless asked), and runs on a Dask
cluster: controllers travel, results are identical bit for bit whatever runs them, even when a worker
dies mid-run, and a scheduler that cannot be reached or is lost is one line naming --scheduler."""

import contextvars
import importlib.util
import os
import pickle
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import navservo as nv
from navservo import compare as C
from navservo import parallel, sweep
from navservo.demo import demo_problem
from navservo.options import Options
from navservo.parallel import Progress, Status
from navservo.simulate import random_starts


def test_progress_and_status_are_silent_into_a_capture_and_shown_when_asked(capsys):
    assert not parallel.interactive()                  # pytest's capture is neither a terminal nor a notebook
    Progress("job", 10)(10)
    Status("job")("a step")
    assert capsys.readouterr().err == ""
    bar = Progress("job", 10, True)
    for _ in range(10):
        bar(1)
    status = Status("job", True)
    status("the first step")
    status("the second step")
    status.clear()
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "job [###                           ] 1/10" and err[9].endswith("] 10/10") and len(err) == 12
    assert err[10:] == ["job: the first step ...", "job: the second step ..."]


def test_on_a_terminal_a_status_is_one_line_redrawn_and_erased(capsys, monkeypatch):
    monkeypatch.setattr(parallel, "interactive", lambda: True)
    status = Status("verify")
    status("5. compiled phi " + "x" * 500)
    status.clear()
    err = capsys.readouterr().err
    assert err.startswith("\rverify: 5. compiled phi x") and err.endswith("\x1b[K\r\x1b[K") and "\n" not in err
    assert len(err.split("\x1b[K")[0]) <= 200                                  # cut to the terminal's width


def test_a_notebook_s_stderr_counts_as_read_as_written(monkeypatch):
    OutStream = type("OutStream", (), {"__module__": "ipykernel.iostream", "isatty": lambda self: False})
    monkeypatch.setattr(sys, "stderr", OutStream())
    assert parallel.interactive() and Progress("job", 1).show and Status("job").show


#: The cluster tests need Dask (navservo[cluster], in dev); the progress tests above do not.
requires_dask = pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="needs navservo[cluster]")


def within(seconds: float, run):
    """run() in a thread of this context (the same current Dask client), or a test failure after ``seconds``:
    a run on a cluster that never ends must not hang the suite."""
    out: list = []
    thread = threading.Thread(target=contextvars.copy_context().run, daemon=True,
                              args=(lambda: out.append(_outcome(run)),))
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        pytest.fail(f"the run on the cluster did not finish within {seconds:g} s")
    ok, value = out[0]
    if not ok:
        raise value
    return value


def _outcome(run):
    try:
        return True, run()
    except BaseException as exc:        # re-raised in the test's thread
        return False, exc


@pytest.fixture(scope="module")
def cluster():
    """A local cluster of 2 one-thread worker processes, and its scheduler's address."""
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with distributed.Client(lc) as client:
            yield lc, client


@requires_dask
def test_every_controller_pickles_as_its_parameters(ctrl_image, camera, edge):
    hybrid, q0 = demo_problem()
    Q = np.array([[0.2, 0.5, 3.5], [-0.3, 0.1, 2.5]])
    for c in (ctrl_image, nv.EdgeController(camera, edge, k=4.0, metric="identity", gain=0.7, inertia=0.01)):
        back = pickle.loads(pickle.dumps(c))
        assert back is not c and np.array_equal(back.compiled.goal_input, c.compiled.goal_input)
        assert (back.gain, back.inertia, back.metric) == (c.gain, c.inertia, c.metric)
        assert np.array_equal(back.u(Q), c.u(Q)) and np.array_equal(back.evaluate(Q)[1], c.evaluate(Q)[1])
    back = pickle.loads(pickle.dumps(hybrid))
    assert np.array_equal(back.margins(q0[None]), hybrid.margins(q0[None]), equal_nan=True)
    assert [p.subgoal.tolist() for p in back.prepares_graph()] == [p.subgoal.tolist() for p in hybrid.prepares_graph()]
    assert len(pickle.dumps(ctrl_image)) < 2000          # parameters, not compiled state


@requires_dask
def test_a_sweep_and_a_comparison_on_a_cluster_equal_the_local_run(cluster, ctrl_image):
    lc, _ = cluster
    address = lc.scheduler_address
    starts = random_starts(ctrl_image, 300, np.random.default_rng(4))
    local = sweep.run_many(ctrl_image, starts, Options(), progress=False)
    remote = sweep.run_many(ctrl_image, starts, Options(), progress=False, scheduler=address)
    for name in ("reasons", "times", "errors", "evaluations", "min_one_minus_phi"):
        assert np.array_equal(getattr(local, name), getattr(remote, name)), name
    kw = dict(laws=["nf", "ibvs-desired", "pbvs-ekf"], perturbations=["none", "30 Hz", "noise 0.003"], progress=False)
    here = C.compare(ctrl_image, 40, seed=3, **kw)
    there = C.compare(ctrl_image, 40, seed=3, scheduler=address, **kw)
    assert here.outcomes.keys() == there.outcomes.keys()
    for key in here.outcomes:
        assert np.array_equal(here.outcomes[key], there.outcomes[key], equal_nan=True), key
    hybrid, _ = demo_problem()
    a = nv.monte_carlo(hybrid, 30, seed=2, progress=False)
    b = nv.monte_carlo(hybrid, 30, seed=2, progress=False, scheduler=address)
    assert np.array_equal(a.times, b.times) and np.array_equal(a.reasons, b.reasons)


@pytest.mark.slow
@requires_dask
def test_a_worker_that_dies_mid_run_changes_nothing(cluster, ctrl_image):
    lc, client = cluster
    expected = nv.monte_carlo(ctrl_image, 4000, seed=9, plant="second-order", progress=False)
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one():
        time.sleep(0.5)
        os.kill(pids[0], signal.SIGKILL)
        killed.append(time.monotonic())

    threading.Thread(target=kill_one, daemon=True).start()
    got = within(240, lambda: nv.monte_carlo(ctrl_image, 4000, seed=9, plant="second-order", progress=False,
                                             scheduler=lc.scheduler_address))
    ended = time.monotonic()
    assert killed and killed[0] < ended, "the worker was not killed during the run"
    assert np.array_equal(got.times, expected.times) and np.array_equal(got.reasons, expected.reasons)
    assert np.array_equal(got.errors, expected.errors)


@requires_dask
def test_a_run_waits_on_its_own_client_whichever_client_is_current(cluster, ctrl_image):
    """Dask's wait and as_completed take the current client's loop: with another client current (the fixture's,
    a notebook's) the run's futures were awaited on a foreign loop, racing its connections (the hangs in CI)."""
    import distributed

    lc, _ = cluster
    expected = nv.monte_carlo(ctrl_image, 40, seed=2, progress=False)
    release = threading.Event()
    with distributed.Client(lc.scheduler_address) as other:       # current, on an event loop of its own
        other.loop.add_callback(release.wait, 60)                 # which is blocked for the next minute
        t0 = time.monotonic()
        try:
            got = within(240, lambda: nv.monte_carlo(ctrl_image, 40, seed=2, progress=False,
                                                     scheduler=lc.scheduler_address))
        finally:
            release.set()
    assert time.monotonic() - t0 < 30, "the run waited on the current client's blocked loop"
    assert np.array_equal(got.times, expected.times) and np.array_equal(got.reasons, expected.reasons)


@requires_dask
def test_asking_for_a_cluster_without_dask_says_which_extra(monkeypatch, ctrl_image):
    import builtins

    real = builtins.__import__

    def no_dask(name, *args, **kw):
        if name.split(".")[0] in ("distributed", "dask"):
            raise ImportError(name)
        return real(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(ValueError, match=r'navservo\[cluster\]'):
        nv.monte_carlo(ctrl_image, 5, scheduler="tcp://127.0.0.1:1")
    for bad in ("cluster", 3, "localhost"):
        with pytest.raises(ValueError, match="scheduler"):
            nv.monte_carlo(ctrl_image, 5, scheduler=bad)


@requires_dask
def test_the_dask_address_variable_is_dask_s_own(monkeypatch):
    from navservo.parallel import DASK_ADDRESS_VARIABLE, scheduler_name

    assert DASK_ADDRESS_VARIABLE == "DASK_SCHEDULER_ADDRESS"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://10.0.0.1:8786")
    assert scheduler_name(None) == "tcp://10.0.0.1:8786" and scheduler_name("threads") == "threads"
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    assert scheduler_name(None) == "threads"


def _navservo(*args):
    return subprocess.run([sys.executable, "-m", "navservo.cli", *map(str, args)], capture_output=True, text=True)


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("bad, why", [
    ("tcp://[::1", "Invalid IPv6 URL"), ("tcp://10.0.0.1", "no port"), ("tcp://h:0", "no port"),
    ("tcp://:8786", "no host"), ("tpc://h:8786", "unknown protocol 'tpc'"), ("tcp://h:99999", "out of range"),
    ("tcp://h:8786/x", "nothing may follow the port"),
])
@requires_dask
def test_a_malformed_scheduler_address_is_refused_before_any_work(bad, why):
    from navservo.parallel import SchedulerError, scheduler_name

    with pytest.raises(SchedulerError, match=rf"^scheduler: .*{re.escape(repr(bad))} \(.*{re.escape(why)}"):
        scheduler_name(bad)
    run = _navservo("compare", "--n", "1", "--scheduler", bad)
    assert run.returncode == 2 and run.stderr.strip().splitlines()[-1].startswith(
        "navservo compare: error: argument --scheduler: ") and why in run.stderr, run.stderr


@requires_dask
def test_well_formed_scheduler_addresses_pass_as_given():
    from navservo.parallel import scheduler_name

    for good in ("tcp://10.0.0.1:8786", "tcp://[::1]:8786", "tls://scheduler.example.org:8786", "ws://h:1",
                 "inproc://192.0.2.2/24291/1"):
        assert scheduler_name(good) == good


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@requires_dask
def test_an_unreachable_scheduler_is_one_line_after_a_short_wait(tmp_path):
    from navservo.parallel import CONNECT_TIMEOUT

    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    run = _navservo("compare", "--n", "2", "--quiet", "--scheduler", address, "--out", tmp_path / "out")
    assert time.monotonic() - t0 < CONNECT_TIMEOUT + 10 and CONNECT_TIMEOUT <= 5
    assert run.returncode == 2 and _one_line(run.stderr) == (
        f"navservo compare: --scheduler: could not connect to {address} within {CONNECT_TIMEOUT:g} s (is a Dask "
        "scheduler running there?); nothing was written")
    assert not (tmp_path / "out").exists()


#: A scheduler with a worker in one process that dies (os._exit) when its first task finishes: mid-run
#: whatever the machine's speed.
DOOMED = """
import os, distributed
from distributed.diagnostics.plugin import SchedulerPlugin

class Die(SchedulerPlugin):
    def transition(self, key, start, finish, *args, **kw):
        if finish == "memory":
            os._exit(1)

lc = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                              dashboard_address=None)
lc.scheduler.add_plugin(Die())
print(lc.scheduler_address, flush=True)
import time; time.sleep(120)
"""


@pytest.fixture
def doomed():
    """The address of a scheduler that dies mid-run."""
    proc = subprocess.Popen([sys.executable, "-c", DOOMED], stdout=subprocess.PIPE, text=True)
    try:
        yield proc.stdout.readline().strip()
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()


@requires_dask
def test_a_scheduler_lost_mid_run_stops_with_one_line_and_writes_nothing(tmp_path, doomed):
    run = _navservo("compare", "--n", "100", "--quiet", "--scheduler", doomed, "--out", tmp_path / "out")
    line = _one_line(run.stderr)
    assert run.returncode == 2, run.stderr
    assert re.fullmatch(rf"navservo compare: --scheduler: lost the connection to {re.escape(doomed)} after \d+ of "
                        r"\d+ tasks; their results are discarded; nothing was written", line), line
    assert not (tmp_path / "out").exists()


@requires_dask
def test_a_lost_scheduler_s_client_is_not_reused(doomed, ctrl_image):
    from navservo.parallel import CONNECT_TIMEOUT, SchedulerError

    with pytest.raises(SchedulerError, match=f"^scheduler: lost the connection to {re.escape(doomed)} after"):
        nv.monte_carlo(ctrl_image, 200, seed=1, progress=False, scheduler=doomed)
    t0 = time.monotonic()
    with pytest.raises(SchedulerError, match=f"^scheduler: could not connect to {re.escape(doomed)} within"):
        nv.monte_carlo(ctrl_image, 5, progress=False, scheduler=doomed)
    assert time.monotonic() - t0 < CONNECT_TIMEOUT + 5

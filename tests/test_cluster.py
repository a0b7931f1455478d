"""On a Dask cluster: controllers travel, and results are identical bit for bit whatever runs them,
even when a worker dies mid-run."""

import os
import pickle
import signal
import threading
import time

import numpy as np
import pytest

import navservo as nv
from navservo import compare as C
from navservo import sweep
from navservo.demo import demo_problem
from navservo.options import Options
from navservo.simulate import random_starts

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """A local cluster of 2 one-thread worker processes, and its scheduler's address."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with distributed.Client(lc) as client:
            yield lc, client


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
    got = nv.monte_carlo(ctrl_image, 4000, seed=9, plant="second-order", progress=False,
                         scheduler=lc.scheduler_address)
    ended = time.monotonic()
    assert killed and killed[0] < ended, "the worker was not killed during the run"
    assert np.array_equal(got.times, expected.times) and np.array_equal(got.reasons, expected.reasons)
    assert np.array_equal(got.errors, expected.errors)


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


def test_the_dask_address_variable_is_dask_s_own(monkeypatch):
    from navservo.parallel import DASK_ADDRESS_VARIABLE, scheduler_name

    assert DASK_ADDRESS_VARIABLE == "DASK_SCHEDULER_ADDRESS"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://10.0.0.1:8786")
    assert scheduler_name(None) == "tcp://10.0.0.1:8786" and scheduler_name("threads") == "threads"
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    assert scheduler_name(None) == "threads"

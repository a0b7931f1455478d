"""`navservo bench` runs and its JSON has every figure (a smoke test: speed is never asserted)."""

import json

import pytest

from navservo.derive import bench


@pytest.mark.slow
def test_bench_runs_and_reports_every_field(tmp_path, monkeypatch):
    """Every figure but the derivation's own time, which is timed around a stand-in (test_codegen derives)."""
    derived = []
    monkeypatch.setattr(bench.codegen, "generate", lambda out_dir: derived.append(out_dir.is_dir()))
    out = tmp_path / "bench.json"
    res = bench.run(n=2000, repeats=1, json_path=out)
    assert derived == [True]                                     # timed into a folder of its own
    data = json.loads(out.read_text())
    assert data.keys() == res.keys()
    for key in ("single_call_seconds", "batch_seconds_per_state", "simulator", "instructions",
                "generate_seconds", "machine", "states"):
        assert key in data
    assert "navservo grad (Python call)" in data["single_call_seconds"]
    assert {"navservo evaluate (batch)", "SymPy lambdify (numpy)", "casadi.Function map (batch)"} <= \
        set(data["batch_seconds_per_state"])
    # a C compiler is required (the README's quick start): the pure C loops must be measured; only the
    # opt-in libmvec build may be missing (no libmvec on the machine)
    assert {"generated C in a pure C loop", "batch kernel in a pure C loop"} <= set(data["batch_seconds_per_state"])
    assert set(data.get("pure_c_error", {})) <= {"batch kernel on libmvec (pure C loop)"}, data.get("pure_c_error")
    assert all(v > 0 for v in data["batch_seconds_per_state"].values())
    assert data["instructions"]["phi_grad_generated"] > data["instructions"]["phi_alone"] > 0
    assert data["batch_kernel_bit_identical_to_extension"] is True
    if "batch kernel on libmvec (pure C loop)" in data["batch_seconds_per_state"]:
        # the opt-in libmvec build: close to the exact kernel (the README gives 115 ulps in phi), not equal
        acc = data["libmvec_accuracy"]
        assert acc["phi_max_ulps"] < 1e4
        assert acc["one_minus_phi_max_relative"] < 1e-8 and acc["grad_max_relative"] < 1e-8


def test_each_figure_s_name_is_on_stderr_while_it_is_measured(capsys, monkeypatch):
    """Before: a minute with no output (bench.run sets the status; here set by hand)."""
    from navservo.parallel import Status

    monkeypatch.setattr(bench, "_status", Status("bench", True))
    bench._median(lambda: None, 1, "SymPy lambdify (math)")
    assert capsys.readouterr().err == "bench: SymPy lambdify (math) ...\n"

"""SymForce's row of `navservo bench`, measured in SymForce's own environment.

SymForce's wheel brings its own SymEngine, which replaces the LLVM build `navservo bench`
compares against, so this script runs apart, in a virtual environment of its own:

    python3 -m venv /tmp/symforce && . /tmp/symforce/bin/activate
    pip install symforce && pip install -e ".[derive]"
    python benchmarks/symforce_row.py [--n 100000] [--repeats 5] [--json FILE]

It generates C++ with SymForce (its sympy backend, so the very SymPy expressions navservo derives)
for phi, 1 - phi and grad phi at k = 4, in two versions:
- "navservo's formulas": the stable forms and the hand-derived gradient navservo generates;
- "SymForce's Jacobian": the stable phi, differentiated by SymForce (what a SymForce user writes).
Each is compiled with the flags of navservo's extension (g++, Eigen from CasADi's wheel) and timed
in a pure C++ loop over the bench's states, beside navservo's scalar function and batch kernel in
the same run.  Accuracy is measured against the 50-digit reference on bench states and on states
near the boundary of V (1 - phi < 1e-6), where cancellation shows.
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
HARNESS = r"""
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include "nav_sf.h"
int main(int argc, char **argv) {
    long n = atol(argv[1]), reps = atol(argv[2]);
    double *q = (double *)malloc(sizeof(double) * 3 * n), p[17];
    FILE *f = fopen(argv[3], "rb");
    if (fread(q, sizeof(double), 3 * n, f) != (size_t)(3 * n) || fread(p, sizeof(double), 17, f) != 17) return 1;
    fclose(f);
    double *out = (double *)malloc(sizeof(double) * 5 * n), sink = 0;
    for (long r = -1; r < reps; ++r) {                 /* repeat -1 warms up, untimed */
        timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (long i = 0; i < n; ++i) {
            double *o = out + 5 * i;
            sym::NavSf<double>(q[3 * i], q[3 * i + 1], q[3 * i + 2], p[0], p[1], p[2], p[3], p[4], p[5], p[6],
                               p[7], p[8], p[9], p[10], p[11], p[12], p[13], p[14], p[15], p[16],
                               o, o + 1, o + 2, o + 3, o + 4);
            sink += o[2];
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        if (r >= 0) printf("%.6f ", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n);
    }
    printf("%g\n", sink);
    f = fopen(argv[4], "wb");
    if (f == NULL || fwrite(out, sizeof(double), 5 * n, f) != (size_t)(5 * n)) return 1;
    fclose(f);
    return 0;
}
"""


def _expressions(own_jacobian: bool):
    """phi, 1 - phi and grad phi at k = 4 as single SymPy expressions in (q, prepared geometry, goal)."""
    import sympy as sp

    from navservo.derive import model as M

    m = M.build("rational", integer_k=4)

    def inline(e):
        for sym, rhs in reversed(m.steps):
            e = e.subs(sym, rhs)
        return M.hoist(e)

    phi, omp = inline(m.phi), inline(m.one_minus_phi)
    grad = [sp.diff(phi, qi) for qi in M.Q] if own_jacobian else [inline(g) for g in m.grad]
    return phi, omp, grad


def _generate(own_jacobian: bool, out_dir: Path) -> Path:
    from symforce import codegen
    from symforce.values import Values

    from navservo.derive import model as M

    phi, omp, grad = _expressions(own_jacobian)
    inputs = Values(**{str(s): s for s in (*M.Q, *M.PREPARED, *M.GOAL)})
    outputs = Values(phi=phi, one_minus_phi=omp, grad0=grad[0], grad1=grad[1], grad2=grad[2])
    cg = codegen.Codegen(inputs=inputs, outputs=outputs, config=codegen.CppConfig(), name="nav_sf")
    data = cg.generate_function(output_dir=out_dir, skip_directory_nesting=True)
    return Path(data.generated_files[0]).parent


def _run(header_dir: Path, Q, params, repeats: int, work: Path) -> tuple[float, float, np.ndarray]:
    import casadi

    from navservo.derive import bench

    (work / "harness.cpp").write_text(HARNESS)
    (work / "states.bin").write_bytes(Q.tobytes() + params.tobytes())
    eigen = Path(casadi.__file__).parent / "include" / "eigen3"
    exe = work / "harness"
    subprocess.run(["g++", "-std=c++17", *bench.CFLAGS, f"-I{header_dir}", f"-I{eigen}", str(work / "harness.cpp"),
                    "-o", str(exe)], check=True, capture_output=True)
    out = subprocess.run([str(exe), str(len(Q)), str(repeats), str(work / "states.bin"), str(work / "out.bin")],
                         capture_output=True, text=True, check=True).stdout.split()
    times = np.array([float(v) for v in out[:-1]])
    med = float(np.median(times))
    return med, float((times.max() - times.min()) / med), np.fromfile(work / "out.bin").reshape(-1, 5)


def _errors(ref, geometry: dict, goal: dict, Q, values) -> dict:
    """Largest relative errors of phi, 1 - phi and grad (norm-wise) against 50 digits; inf where not finite."""
    import mpmath

    worst = {"phi": 0.0, "one_minus_phi": 0.0, "grad": 0.0}
    for q, (phi, omp, *g) in zip(Q, values, strict=True):
        digits = 50
        p_ref, g_ref = ref.phi_grad(q, geometry, goal, digits)
        while 1 - p_ref < mpmath.mpf(10) ** (30 - digits):
            digits *= 2
            p_ref, g_ref = ref.phi_grad(q, geometry, goal, digits)
        with mpmath.workdps(digits):
            omp_ref = 1 - p_ref
            gn = mpmath.sqrt(sum(c**2 for c in g_ref))
            errs = {"phi": abs(phi - p_ref) / p_ref, "one_minus_phi": abs(omp - omp_ref) / omp_ref,
                    "grad": mpmath.sqrt(sum((a - b) ** 2 for a, b in zip(g, g_ref, strict=True))) / gn}
        for k, e in errs.items():
            e = float(e) if np.all(np.isfinite([phi, omp, *g])) else float("inf")
            worst[k] = max(worst[k], e)
    return worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=100_000, help="states to time (default 10^5, as navservo bench)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats; medians are reported (default 5)")
    parser.add_argument("--check", type=int, default=200, help="states per set checked against 50 digits (default 200)")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args(argv)
    for name in ("n", "repeats", "check"):
        if getattr(args, name) < 1:
            parser.error(f"--{name}: must be at least 1")
    try:
        import symforce

        symforce.set_symbolic_api("sympy")      # SymForce on the very SymPy expressions navservo derives
        symforce.set_epsilon_to_zero()          # no epsilon added: the same formulas
        logging.getLogger("symforce").setLevel(logging.ERROR)   # its warning that epsilon is zero: intended
    except ImportError:
        print("symforce_row: needs SymForce (pip install symforce) in its own virtual environment; see --help",
              file=sys.stderr)
        return 2

    import navservo as nv
    from navservo.derive import bench
    from navservo.derive.reference import Reference
    from navservo.simulate import random_starts

    ctrl, Q, params, _ = bench._problem(args.n)
    geometry = nv.geometry.geometry_values(ctrl.camera, ctrl.edge)
    goal = ctrl.goal_parameters
    pool = random_starts(ctrl, 200_000, np.random.default_rng(1), box=((-1.6, -4.0, 0.05), (1.6, 4.0, 8.0)))
    near = pool[ctrl.evaluate(pool)[1] < 1e-6][: args.check]
    ref = Reference()
    rng = np.random.default_rng(2)
    sample = Q[rng.choice(len(Q), min(args.check, len(Q)), replace=False)]
    result: dict = {"symforce": symforce.__version__, "states": len(Q), "repeats": args.repeats,
                    "near_boundary_states": len(near), "rows": {}}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, extra, is_batch in bench.PURE_C[:2]:
            c = bench._pure_c(Q, params, args.repeats, work, ctrl.compiled.name, name, extra, is_batch)
            result["rows"][name] = {"ns_per_state": c["ns_per_state"], "spread": bench.SPREAD[name]}
        mine = np.column_stack(ctrl.evaluate(np.vstack([sample, near])))    # the batch kernel's values
        result["rows"][bench.PURE_C[1][0]].update(
            errors_bench_states=_errors(ref, geometry, goal, sample, mine[:len(sample)]),
            errors_near_boundary=_errors(ref, geometry, goal, near, mine[len(sample):]))
        for label, own in (("SymForce, navservo's formulas", False), ("SymForce, its own Jacobian", True)):
            t0 = time.perf_counter()
            header = _generate(own, work / ("own" if own else "formulas"))
            generate_s = time.perf_counter() - t0
            ns, spread, out = _run(header, Q, params, args.repeats, work)
            _, _, near_out = _run(header, near, params, 1, work) if len(near) else (0, 0, np.empty((0, 5)))
            result["rows"][label] = {
                "ns_per_state": ns, "spread": spread, "generate_seconds": generate_s,
                "errors_bench_states": _errors(ref, geometry, goal, sample, _pick(out, Q, sample)),
                "errors_near_boundary": _errors(ref, geometry, goal, near, near_out)}
    base = result["rows"][bench.PURE_C[0][0]]["ns_per_state"]
    print(f"SymForce {result['symforce']}, {len(Q)} states, median of {args.repeats} repeats "
          f"(accuracy: {len(sample)} bench states, {len(near)} with 1 - phi < 1e-6, against 50 digits)")
    print(f"{'':38s} {'ns a state':>10s} {'ratio':>6s}   max relative error: phi, 1 - phi, grad (near dV)")
    for label, row in result["rows"].items():
        ns = row.get("ns_per_state")
        timing = f"{ns:10.1f} {ns / base:6.2f}" if ns else f"{'':10s} {'':6s}"
        e = row.get("errors_near_boundary")
        errs = f"   {e['phi']:.1e}, {e['one_minus_phi']:.1e}, {e['grad']:.1e}" if e else ""
        print(f"  {label:36s} {timing}{errs}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


def _pick(out: np.ndarray, Q: np.ndarray, sample: np.ndarray) -> np.ndarray:
    """The rows of out that belong to the sampled states."""
    index = {q.tobytes(): i for i, q in enumerate(Q)}
    return out[[index[q.tobytes()] for q in sample]]


if __name__ == "__main__":
    sys.exit(main())

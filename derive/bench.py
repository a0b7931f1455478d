"""`navservo bench`: this controller's phi and grad phi, evaluated every way there is, in one run.

The same states (10^5 visible states of the default problem, seeded) and parameters for
every contender.  SymPy and SymEngine evaluate the paper's formula for phi and SymPy's
gradient of it (what a user of those tools would write); casadi.Function and the pure C
loop use the very graph navservo generates.  Figures are medians over repeats; the ratio
column is each figure over navservo's.  Needs the derive extra (and symengine, optional).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp

from navservo.parallel import Status

from . import codegen
from . import model as M

GENERATED = Path(__file__).resolve().parent.parent / "generated"
HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "navservo_generated.h"
int main(int argc, char **argv) {
    long n = atol(argv[1]), reps = atol(argv[2]);
    double *q = malloc(sizeof(double) * 3 * n), p[32], phi, omp, g[3], sink = 0, w[256];
    casadi_int iw[8];
    FILE *f = fopen(argv[3], "rb");
    if (fread(q, sizeof(double), 3 * n, f) != (size_t)(3 * n)) return 1;
    if (fread(p, sizeof(double), NPARAMS, f) != NPARAMS) return 1;
    fclose(f);
    const casadi_real *arg[3] = {0, p, p + NGEOMETRY};
#ifdef BATCH   /* the batch kernel over all states, its outputs (phi, 1 - phi, grad) written to argv[4] */
    double *out = malloc(sizeof(double) * 5 * n);
    casadi_real *res[3] = {out, out + n, out + 2 * n};
    arg[0] = q;
#else          /* the scalar function in a loop over states */
    casadi_real *res[3] = {&phi, &omp, g};
#endif
    for (long r = -1; r < reps; ++r) {          /* repeat -1 warms up (page faults, caches), untimed */
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
#ifdef BATCH
        BATCH(n, arg, res);
        sink += out[2 * n];
#else
        for (long i = 0; i < n; ++i) { arg[0] = q + 3 * i; FUNC(arg, res, iw, w, 0); sink += g[0]; }
#endif
        clock_gettime(CLOCK_MONOTONIC, &b);
        if (r >= 0) printf("%.6f ", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n);   /* ns a state */
    }
    printf("%g\n", sink);
#ifdef BATCH
    f = fopen(argv[4], "wb");
    if (f == NULL || fwrite(out, sizeof(double), 5 * n, f) != (size_t)(5 * n)) return 1;
    fclose(f);
#endif
    (void)iw; (void)w; (void)phi; (void)omp; (void)g;
    return 0;
}
"""
#: The variants of the pure C loop: (figure name, extra compiler arguments, batch kernel?).
PURE_C = (("generated C in a pure C loop", (), False),
          ("batch kernel in a pure C loop", (), True),
          ("batch kernel on libmvec (pure C loop)", ("-DNAVSERVO_LIBMVEC", "-lmvec"), True))
#: The flags the extension is built with (pyproject.toml).
CFLAGS = ("-O2", "-fno-fast-math", "-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math")


#: The spread of every figure measured in this run: name -> (max - min) / median over its repeats.
SPREAD: dict[str, float] = {}


def _summary(name: str, times) -> float:
    """The median of repeated timings, with their spread recorded under ``name``."""
    times = np.asarray(times, dtype=float)
    med = float(np.median(times))
    SPREAD[name] = float((times.max() - times.min()) / med) if med > 0 else 0.0
    return med


#: What a run is measuring now, on stderr (``run`` sets it; silent otherwise).
_status = Status("bench", False)


def _median(fn, repeats: int, name: str = "") -> float:
    _status(name)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return _summary(name or f"figure {len(SPREAD)}", times)


def _problem(n: int):
    import navservo as nv
    from navservo.simulate import random_starts

    ctrl = nv.EdgeController(nv.Camera(), nv.Edge(), goal=(0.0, 0.0, 3.0), k=4.0)
    Q = random_starts(ctrl, n, np.random.default_rng(0), box=((-1.2, -2.5, 0.5), (1.2, 2.5, 6.0)))
    c = ctrl.compiled
    params = np.concatenate([c.geometry, c.goal_input])     # prepared geometry and goal
    raw = nv.geometry.geometry_values(ctrl.camera, ctrl.edge)
    symbolic = np.array([*(raw[str(s)] for s in M.GEOMETRY), *c.goal_input])
    return ctrl, Q, params, symbolic


def _pure_c(Q, params, repeats, workdir: Path, func: str, name: str = PURE_C[0][0], extra=(),
            batch: bool = False) -> dict:
    """A C program timing ``func`` (or its batch kernel) over Q; with the batch kernel also its outputs."""
    src = workdir / "harness.c"
    src.write_text(HARNESS)
    (workdir / "states.bin").write_bytes(Q.tobytes() + params.tobytes())
    exe, outputs = workdir / "harness", workdir / "outputs.bin"
    cc = os.environ.get("CC", "cc")
    t0 = time.perf_counter()
    ng = len(params) - 4
    sources = [str(GENERATED / (codegen.BASENAME + ".c"))]
    if batch:
        sources.append(str(GENERATED / (codegen.BATCH + ".c")))
    subprocess.run([cc, *CFLAGS, f"-I{GENERATED}", str(src), f"-DNGEOMETRY={ng}", f"-DNPARAMS={len(params)}",
                    f"-DFUNC={func}", *([f"-DBATCH={func}_batch"] if batch else []), *sources, *extra, "-lm",
                    "-o", str(exe)], check=True, capture_output=True)
    compile_s = time.perf_counter() - t0
    out = subprocess.run([str(exe), str(len(Q)), str(repeats), str(workdir / "states.bin"), str(outputs)],
                         capture_output=True, text=True, check=True).stdout.split()
    res: dict = {"ns_per_state": _summary(name, [float(v) for v in out[:-1]]), "compile_seconds": compile_s}
    if batch:
        res["outputs"] = np.fromfile(outputs).reshape(5, -1)
    return res


def _ulps(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference between a and the reference b, in units in the last place of b."""
    return float(np.max(np.abs(a - b) / np.spacing(np.abs(b))))


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), np.finfo(float).tiny)))


def _instruction_counts(name: str) -> dict:
    import casadi as ca

    spec = next(s for s in codegen.specs() if s.name == name)
    full = codegen.to_casadi_function(spec)
    sx_in = full.sx_in()
    phi_sx = full.call(sx_in)[0]
    phi_only = ca.Function("phi", sx_in, [phi_sx])
    ad = ca.Function("ad", sx_in, [phi_sx, ca.gradient(phi_sx, sx_in[0])], {"cse": True})
    n_full, n_phi, n_ad = full.n_instructions(), phi_only.n_instructions(), ad.n_instructions()
    return {"phi_grad_generated": n_full, "phi_alone": n_phi, "casadi_reverse_ad_with_cse": n_ad,
            "cheap_gradient_ratio": n_full / n_phi, "casadi_ad_ratio": n_ad / n_phi}


def _lambdified(ctrl):
    m = M.build("rational")
    exprs = [m.phi_naive, *[sp.diff(m.phi_naive, qi) for qi in M.Q]]
    args = [*M.Q, *M.GEOMETRY, *M.GOAL]
    return exprs, args


def run(n: int = 100_000, repeats: int = 5, json_path=None, out=sys.stdout, progress: bool | None = None) -> dict:
    """Measure every figure and print the table to ``out``; while measuring, the figure's name is on stderr
    (``parallel.Status``; progress=None: on a terminal or in a notebook)."""
    global _status
    _status = Status("bench", progress)
    _status("the problem and its states")
    ctrl, Q, params, symbolic = _problem(n)
    q = Q[0].copy()
    res: dict = {"machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                             "processor": platform.processor() or platform.machine()},
                 "states": len(Q), "repeats": repeats}
    singles, batches = {}, {}

    singles["navservo grad (Python call)"] = _median(lambda: [ctrl.grad(q) for _ in range(10_000)], repeats,
                                                     "navservo grad (Python call)") / 1e4
    batches["navservo evaluate (batch)"] = _median(lambda: ctrl.evaluate(Q), repeats,
                                                   "navservo evaluate (batch)") / len(Q)
    with tempfile.TemporaryDirectory() as tmp:
        exact: np.ndarray | None = None
        for name, extra, is_batch in PURE_C:
            _status(f"{name}: compile and time")
            try:
                c = _pure_c(Q, params, repeats, Path(tmp), ctrl.compiled.name, name, extra, is_batch)
            except (OSError, subprocess.CalledProcessError) as exc:     # no compiler, or no libmvec
                res.setdefault("pure_c_error", {})[name] = str(getattr(exc, "stderr", "") or exc)[:300]
                continue
            batches[name] = c["ns_per_state"] * 1e-9
            res.setdefault("compile_seconds", {})[name] = c["compile_seconds"]
            if is_batch and exact is None:
                exact = c["outputs"]
                phi, omp, grad = ctrl.evaluate(Q)
                res["batch_kernel_bit_identical_to_extension"] = bool(
                    np.array_equal(exact[0], phi) and np.array_equal(exact[1], omp)
                    and np.array_equal(exact[2:].reshape(-1), grad.reshape(-1)))
            elif is_batch and exact is not None:
                g, g0 = c["outputs"][2:].reshape(-1, 3), exact[2:].reshape(-1, 3)
                res["libmvec_accuracy"] = {
                    "phi_max_ulps": _ulps(c["outputs"][0], exact[0]),
                    "one_minus_phi_max_relative": _rel(c["outputs"][1], exact[1]),
                    "grad_max_relative": float(np.max(np.linalg.norm(g - g0, axis=1) / np.linalg.norm(g0, axis=1)))}

    _status("SymPy: the expressions to lambdify")
    exprs, args = _lambdified(ctrl)
    vals = [*q, *symbolic]
    f_math = sp.lambdify(args, exprs, modules="math", cse=True)
    singles["SymPy lambdify (math)"] = _median(lambda: [f_math(*vals) for _ in range(2000)], repeats,
                                               "SymPy lambdify (math)") / 2000
    f_np = sp.lambdify(args, exprs, modules="numpy", cse=True)
    cols = [*Q.T, *symbolic]
    batches["SymPy lambdify (numpy)"] = _median(lambda: f_np(*cols), repeats, "SymPy lambdify (numpy)") / len(Q)
    try:
        import symengine as se

        se_args = [se.Symbol(str(a)) for a in args]
        f_se = se.Lambdify(se_args, [se.sympify(e) for e in exprs], backend="llvm", cse=True)
        X = np.column_stack([Q, np.tile(symbolic, (len(Q), 1))])
        batches["SymEngine Lambdify (LLVM)"] = _median(lambda: f_se(X), repeats, "SymEngine Lambdify (LLVM)") / len(Q)
    except ImportError:
        res["symengine"] = "not installed (pip install symengine)"
    except Exception as exc:             # installed without its LLVM backend (SymForce's build): say so, go on
        res["symengine"] = f"unusable here ({type(exc).__name__}: {exc})"

    import casadi as ca

    spec = next(s for s in codegen.specs() if s.name == ctrl.compiled.name)
    _status("CasADi: the function")
    f_ca = codegen.to_casadi_function(spec)
    g, gl = ctrl.compiled.geometry, ctrl.compiled.goal_input
    singles["casadi.Function (Python call)"] = _median(lambda: [f_ca(q, g, gl) for _ in range(1000)], repeats,
                                                       "casadi.Function (Python call)") / 1000
    f_map = f_ca.map(len(Q))
    QT = ca.DM(Q.T)
    batches["casadi.Function map (batch)"] = _median(lambda: f_map(QT, g, gl), repeats,
                                                     "casadi.Function map (batch)") / len(Q)

    import navservo as nv

    tr = nv.simulate(ctrl, (0.3, 1.0, 4.0))
    t_one = _median(lambda: nv.simulate(ctrl, (0.3, 1.0, 4.0)), repeats, "simulator: one trajectory")
    mc_n = 2000
    t_mc = _median(lambda: nv.monte_carlo(ctrl, mc_n, seed=0, workers=os.cpu_count() or 1, progress=False),
                   max(3, min(repeats, 5)), "simulator: 2000 trajectories")
    res["simulator"] = {"evaluations_per_second_in_trajectory": tr.evaluations / t_one,
                        "trajectories_per_second_all_cores": mc_n / t_mc}
    with tempfile.TemporaryDirectory() as tmp:
        res["generate_seconds"] = _median(lambda: codegen.generate(Path(tmp)), 1, "navservo generate")
    res["evaluated_function"] = ctrl.compiled.name
    _status("instruction counts")
    res["instructions"] = _instruction_counts(ctrl.compiled.name)

    base_single = singles["navservo grad (Python call)"]
    base_batch = batches["navservo evaluate (batch)"]
    res["single_call_seconds"] = singles
    res["batch_seconds_per_state"] = batches
    res["spread"] = dict(SPREAD)
    _status.clear()
    _status = Status("bench", False)
    print(f"{'single state, one call':44s} {'median':>12s} {'ratio':>8s} {'spread':>8s}", file=out)
    for name, t in singles.items():
        print(f"  {name:42s} {t * 1e6:9.3f} us {t / base_single:8.2f} {100 * SPREAD.get(name, 0):7.1f}%", file=out)
    print(f"{'batch of ' + str(len(Q)) + ' states, per state':44s}", file=out)
    for name, t in batches.items():
        print(f"  {name:42s} {t * 1e9:9.1f} ns {t / base_batch:8.2f} {100 * SPREAD.get(name, 0):7.1f}%", file=out)
    print(f"(median of {repeats} repeats; spread = (max - min) / median)", file=out)
    s = res["simulator"]
    print(f"simulator: {s['evaluations_per_second_in_trajectory']:.3g} evaluations/s in a trajectory, "
          f"{s['trajectories_per_second_all_cores']:.3g} trajectories/s on all cores", file=out)
    ins = res["instructions"]
    print(f"instructions: phi + grad {ins['phi_grad_generated']}, phi alone {ins['phi_alone']} "
          f"(ratio {ins['cheap_gradient_ratio']:.2f}); CasADi reverse AD with CSE {ins['casadi_reverse_ad_with_cse']} "
          f"(ratio {ins['casadi_ad_ratio']:.2f})", file=out)
    scalar = batches.get(PURE_C[0][0])
    if scalar:
        kernels = {n: batches[n] for n, _, b in PURE_C if b and n in batches}
        ratios = {"navservo evaluate (batch)": base_batch, **kernels}
        res["over_scalar_pure_c_loop"] = {n: t / scalar for n, t in ratios.items()}
        print("against the scalar function in a pure C loop: "
              + ", ".join(f"{n} {r:.2f}x" for n, r in res["over_scalar_pure_c_loop"].items()), file=out)
    if "libmvec_accuracy" in res:
        a = res["libmvec_accuracy"]
        print(f"libmvec against the bit-identical kernel: phi {a['phi_max_ulps']:.0f} ulps, 1 - phi "
              f"{a['one_minus_phi_max_relative']:.1e} and grad {a['grad_max_relative']:.1e} relative at most", file=out)
    if "batch_kernel_bit_identical_to_extension" in res:
        print(f"batch kernel bit-identical to evaluate(Q): {res['batch_kernel_bit_identical_to_extension']}",
              file=out)
    for name, err in res.get("pure_c_error", {}).items():
        print(f"{name}: not measured ({err.strip().splitlines()[-1] if err.strip() else 'failed'})", file=out)
    compile_s = res.get("compile_seconds", {}).get(PURE_C[0][0], float("nan"))
    print(f"navservo generate {res['generate_seconds']:.2f} s; C compile {compile_s:.2f} s", file=out)
    if json_path:
        Path(json_path).write_text(json.dumps(res, indent=2) + "\n")
    return res

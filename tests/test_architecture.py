"""One source of truth: the enumerations the C and Python share, the compiled handle and the
Servo protocol, the options type, and the hand-written C compiled with warnings as errors."""

import dataclasses
import re
import subprocess
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import navservo as nv
from conftest import build_c
from navservo import _compiled, compare, registry
from navservo.options import Options
from navservo.servo import Servo

ROOT = Path(__file__).resolve().parent.parent
C_RUNTIME = ROOT / "runtime" / "c"
GENERATED = ROOT / "generated"


def test_the_extension_was_compiled_with_the_registry():
    assert _compiled.ENUMS == {k: list(v) for k, v in registry.enumerations().items()}
    assert nv._ext.OPTIONS == {name: list(o.names) for name, o in registry.OPTIONS.items()}


def test_options_structs_are_filled_by_name_and_type_or_refused_naming_the_member(ctrl):
    """No option travels as a positional double vector: each struct is filled from a dict of its members,
    an enumeration by its name; a member missing, unknown, of the wrong type or an unknown name is refused."""
    c = ctrl.compiled
    sim, limits = Options().compiled(c.metric, c.gain, c.inertia, c.scale)
    x0, out = np.array([0.2, 0.5, 3.5, 0, 0, 0]), np.empty((1, len(registry.SIM_RESULTS)))

    def run(options, lim=limits):
        nv._ext.simulate_batch(c.function, options, lim, x0, c.geometry, c.goal_input, c.goal, out)

    run(sim)
    assert registry.END_REASONS[int(out[0, 0])] == "converged"
    bad = [({**sim, "plant": 1}, TypeError, r"nav_sim_options\.plant: expected a name"),
           ({**sim, "plant": "third-order"}, ValueError, r"nav_sim_options\.plant: unknown 'third-order'"),
           ({**sim, "substeps": 8.0}, TypeError, r"nav_sim_options\.substeps: expected an int"),
           ({**sim, "safe_hold": 1}, TypeError, r"nav_sim_options\.safe_hold: expected a bool"),
           ({**sim, "gain": "1"}, TypeError, r"nav_sim_options\.gain: expected a float"),
           ({k: v for k, v in sim.items() if k != "gain"}, TypeError,
            rf"nav_sim_options: expected its {len(registry.SIM_OPTIONS.fields)} members"),
           ({**{k: v for k, v in sim.items() if k != "gain"}, "colour": 1.0}, TypeError, r"missing member gain"),
           (list(sim.values()), TypeError, r"nav_sim_options: expected a dict")]
    for options, error, message in bad:
        with pytest.raises(error, match=message):
            run(options)
    with pytest.raises(TypeError, match=r"nav_run_limits\.max_steps: expected an int"):
        run(sim, {**limits, "max_steps": 2e6})


def test_no_option_is_read_back_from_a_double_vector():
    """The first core cast enums and booleans back from doubles ((int)OPT(LAW), OPT(SAFE_HOLD) < 0.5)."""
    for path in [*C_RUNTIME.glob("*.[ch]"), *ROOT.glob("runtime/*.py")]:
        text = path.read_text()
        for pattern in (r"\bOPT\([A-Z_]+\)", r"NAV_(SIM|CMP)_OPT_", r"opt\[NAV_", r"COMPARE_OPTIONS"):
            assert not re.search(pattern, text), (path.name, pattern)


def test_the_rendered_header_numbers_every_name_by_its_position():
    header = (GENERATED / "navservo_enums.h").read_text()
    for prefix, names in registry.enumerations().items():
        for i, name in enumerate(names):
            assert re.search(rf"\bNAV_{prefix}_{registry.c_name(name).upper()} = {i},", header), (prefix, name)
        assert f"NAV_N_{prefix} = {len(names)}" in header
    for prefix in registry.IMPLEMENTED:      # a C function per entry, in registry order
        listed = re.search(rf"#define NAV_{prefix}_LIST\(X\) (.*)", header).group(1)
        assert listed.split() == [f"X({registry.c_name(n)})" for n in registry.enumerations()[prefix]]


def test_every_registered_law_estimator_and_plant_has_its_c_function():
    sources = {p.name: p.read_text() for p in C_RUNTIME.glob("*.c")}
    for law in registry.LAWS:
        assert f"static int law_{registry.c_name(law.name)}(" in sources["laws.c"], law.name
    for name in registry.ESTIMATORS:
        assert f"static int estimate_{registry.c_name(name)}(" in sources["estimators.c"], name
    for name in registry.PLANTS:
        for part in ("flow", "hold"):
            assert f"static void plant_{registry.c_name(name)}_{part}(" in sources["plants.c"], name
    assert list(compare.LAWS) == [law.name for law in registry.LAWS]


def _compile(sources, *flags):
    include = sysconfig.get_paths()["include"]
    return subprocess.run(["cc", "-std=c11", "-fsyntax-only", f"-I{GENERATED}", f"-I{C_RUNTIME}", f"-I{include}",
                           *flags, *map(str, sources)], capture_output=True, text=True)


def test_hand_written_c_compiles_without_warnings():
    run = _compile(sorted(C_RUNTIME.glob("*.c")), "-Wall", "-Wextra", "-Wshadow", "-Werror")
    assert run.returncode == 0, run.stderr


def test_generated_c_compiles_with_warnings_on():
    sources = [GENERATED / "navservo_generated.c", GENERATED / "navservo_batch.c", GENERATED / "navservo_module.c"]
    run = _compile(sources, "-Wall", "-Wextra")
    assert run.returncode == 0, run.stderr


def test_every_generated_function_is_callable_by_name(ctrl):
    for name in _compiled.SIGNATURES:
        assert callable(getattr(nv._ext, name)), name
    (z, v, depth, visible) = _compiled.Compiled("navservo_sense")(ctrl.goal[None, :], ctrl.compiled.geometry)
    assert visible[0, 0] == 1.0 and np.allclose(z[0], ctrl.goal_image)


def test_compiled_handle_is_frozen(ctrl):
    c = ctrl.compiled
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.goal = np.zeros(3)
    for array in (c.geometry, c.goal_input, c.goal):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
    assert _compiled.NAVIGATION_FUNCTIONS[c.function][0] == c.name == "navservo_eval4_rational"
    assert nv.EdgeController(ctrl.camera, ctrl.edge, k=5.0).compiled.name == "navservo_eval_rational"


def test_both_controllers_are_servos(ctrl, camera):
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    hyb = nv.HybridController(camera, tri, goal=tri.facing_pose(0, 4.0))
    for servo in (ctrl, hyb):
        assert isinstance(servo, Servo)
        Q = np.array([servo.goal, [0.0, 0.0, -3.0]])
        assert servo.in_view(Q).tolist() == [True, False]
        m = servo.active_one_minus_phi(Q)
        assert m[0] == pytest.approx(1.0) and np.isnan(m[1])
    with pytest.raises(ValueError, match="controller: expected a navservo.EdgeController or"):
        nv.simulate("ctrl", (0.0, 0.0, 3.0))


def test_a_batch_of_hybrid_runs_matches_single_runs(camera):
    tri = nv.Polygon([(0, 0), (1, 0), (0.5, 0.8)])
    hyb = nv.HybridController(camera, tri, goal=tri.facing_pose(0, 4.0))
    from navservo.simulate import random_starts

    starts = random_starts(hyb, 4, np.random.default_rng(0))
    mc = nv.monte_carlo(hyb, 4, seed=0, progress=False)
    np.testing.assert_array_equal(mc.starts, starts)
    for i, q0 in enumerate(starts):
        tr = nv.simulate(hyb, q0)
        assert (mc.reasons[i], mc.times[i], mc.errors[i]) == (tr.reason, tr.t[-1], tr.final_error)


def test_options_have_one_set_of_defaults_and_name_bad_values():
    o = Options()
    assert (o.plant, o.flow, o.tol, o.max_samples, o.rate) == ("first-order", "barrier", 1e-6, 4000, None)
    assert compare.SETTINGS["tol"] == 1e-3 and compare.SETTINGS["rtol"] == o.rtol
    assert Options.make(o, rate=30).compiled()[0]["hold"] == pytest.approx(1 / 30)
    with pytest.raises(TypeError, match="colour: unknown option"):
        Options.make(colour="red")
    for name, value in [("gain", 0.0), ("tol", -1.0), ("rate", float("nan")), ("substeps", 0), ("max_steps", 1.5),
                        ("max_samples", True), ("plant", "third-order"), ("flow", "fast")]:
        with pytest.raises(ValueError, match=name):
            Options.make(**{name: value})


#: Test files about the whole project rather than one module.
CROSS_CUTTING = {"architecture", "docs", "import", "lint", "packaging"}


def test_tests_mirror_the_modules_they_test():
    """tests/test_<module>.py tests runtime/<module>.py (or _<module>.py) or derive/<module>.py, so a
    maintainer knows where a new test goes (as python-control does)."""
    modules = {p.stem.lstrip("_") for folder in ("runtime", "derive") for p in (ROOT / folder).glob("*.py")}
    for path in (ROOT / "tests").glob("test_*.py"):
        name = path.stem.removeprefix("test_")
        assert name in modules | CROSS_CUTTING, f"{path.name}: no module {name} in runtime/ or derive/"


def test_each_shared_fact_is_written_once():
    """k's bound, the plant names and the servo's statuses live in registry.py (rendered into
    generated/navservo_enums.h); no other source writes them again (k > 7/2 was checked in three files, the
    plants listed in two, the statuses in Python, servo.h and the C example)."""
    from navservo import image_servo

    sources = {p: p.read_text() for p in [*(ROOT / "runtime").glob("*.py"), *C_RUNTIME.glob("*.[ch]"),
                                          ROOT / "examples" / "servo_example.c"] if p.name != "registry.py"}
    for path, text in sources.items():
        assert not re.search(r">\s*3\.5\b|>\s*7\.0?\s*/\s*2", text), path          # a check against 7/2
        assert not re.search(r'(?<!\{)"first-order",\s*"second-order"', text), path   # (a numpydoc {...} may)
        assert not re.search(r'"ok",\s*"predicted"', text) and "NAV_SERVO_OK = 0" not in text, path
    assert image_servo.STATUS == dict(enumerate(registry.SERVO_STATUSES))
    header = (GENERATED / "navservo_enums.h").read_text()
    assert f"#define NAV_K_MIN {registry.K_MIN!r}" in header
    assert "#define NAV_SERVO_NAMES " + ", ".join(f'"{s}"' for s in registry.SERVO_STATUSES) in header


def test_the_generic_core_serves_a_six_dimensional_body_and_a_two_input_plant(tmp_path, c_build):
    """The state's and the command's sizes are the problem's (nav_dims), not 3 written everywhere: the plants,
    the zero-order hold with its path length, the safeguard, the integrator and the run verdicts of
    libnavservo, driven from C for a body in space (6-D pose, 3 lengths) and for a unicycle (3-D pose, 2
    inputs) defined by the test, give the exact answers."""
    program = tmp_path / "dims.c"
    program.write_text(r"""#include <stdio.h>
#include "nav.h"
static int always(void *ctx, const double *x) { (void)ctx; (void)x; return 1; }
static int f_decay(void *ctx, const double *x, double *dx)
{ (void)ctx; for (int i = 0; i < 12; ++i) dx[i] = -x[i]; return 0; }
/* a unicycle: q = (theta, x, y), u = (v, omega): x' = v cos theta, y' = v sin theta, theta' = omega */
static void uni_flow(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u, double *dx)
{ (void)d, (void)p; dx[0] = u[1]; dx[1] = u[0] * cos(x[0]); dx[2] = u[0] * sin(x[0]); dx[3] = dx[4] = dx[5] = 0; }
static void uni_hold(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u, double tau,
                     double *xs)
{   (void)d, (void)p; double th = x[0] + u[1] * tau;   /* exact arcs (omega != 0 here) */
    xs[0] = th; xs[1] = x[1] + u[0] / u[1] * (sin(th) - sin(x[0]));
    xs[2] = x[2] - u[0] / u[1] * (cos(th) - cos(x[0]));
    xs[3] = xs[4] = xs[5] = 0; }
/* certificate: the distance of the body's origin from (0, 0): it must not grow */
static int dist(void *ctx, const double *x, double *v) { (void)ctx; *v = hypot(x[1], x[2]); return 1; }
int main(void) {
    nav_dims space = NAV_DIMS(6, 3, 6), uni = NAV_DIMS(3, 2, 2);
    double x[12] = {0.1, 0.2, 0.3, 1, 2, 3, 0.5, -0.5, 0.25, 1, -2, 2}, u[6] = {1, 1, 1, 3, 4, 12}, xs[12], path = 0;
    nav_hold_period(&NAV_PLANTS[NAV_PLANT_FIRST_ORDER], NULL, &space, always, NULL, x, u, 0.5, 4, xs, &path);
    printf("%.17g %.17g %.17g %.17g\n", xs[0], xs[5], xs[11], path);          /* 0.6 9 0 6.5 */
    nav_hold_period(&NAV_PLANTS[NAV_PLANT_SECOND_ORDER], NULL, &space, always, NULL, x, u, 2.0, 1, xs, NULL);
    printf("%.17g %.17g %.17g\n", xs[3], xs[9], xs[11]);                      /* 1 + 2 + 6 = 9, 1 + 6 = 7, 26 */
    double k[7][NAV_MAX_X] = {{0}}, xn[NAV_MAX_X], err;
    f_decay(NULL, x, k[0]);
    nav_dopri5_step(f_decay, NULL, &space, 12, x, k, 0.1, 1e-12, 1e-10, 1.0, xn, &err, NULL);
    printf("%.17g %.17g\n", xn[11] / x[11], xn[0] / x[0]);                    /* exp(-0.1), both */
    double goal[6] = {0.1 + 2 * M_PI, 0.2, 0.3, 1, 2, 3};
    x[3] += 3e-7;
    nav_limits lim = {.dims = &space, .goal_q = goal, .tol = 1e-6, .t_max = 1, .max_steps = 10, .diverged_at = 1e9,
                      .second_order = 0, .scale = 0.5};
    printf("%.17g %d\n", nav_pose_error(&space, x, goal, 0.5), nav_verdict(&lim, 0, x, 0));   /* 6e-7 converged */
    nav_plant unicycle = {uni_flow, uni_hold};
    double q[6] = {0, 1, 0, 0, 0, 0}, cmd[2] = {1, 1}, qs[6];
    path = 0;
    nav_hold_period(&unicycle, NULL, &uni, always, NULL, q, cmd, M_PI / 2, 64, qs, &path);
    printf("%.17g %.17g %.17g %.17g\n", qs[0], qs[1], qs[2], path);          /* pi/2, 2, 1, about pi/2 */
    nav_hold_check h = {.plant = &unicycle, .dims = &uni, .certificate = dist, .ctx = NULL, .hold = 1.0,
                        .substeps = 8, .umax = 0, .second_order = 0, .robust = NULL};
    double away[2] = {1, 0.5};                 /* from (1, 0) heading +x: drives away, shortened to a stop */
    int ok = nav_shorten_hold(&h, q, away);
    printf("%d %.17g %.17g\n", ok, away[0], away[1]);                          /* 0 0 0 */
    return 0;
}
""")
    exe = build_c(program, c_build, tmp_path / "dims")
    out = [list(map(float, line.split())) for line in
           subprocess.run([str(exe)], capture_output=True, text=True, timeout=60).stdout.splitlines()]
    assert out[0] == pytest.approx([0.6, 9.0, 0.0, 6.5], abs=1e-15)      # first order: q + T u, qdot 0; 13 T
    assert out[1] == pytest.approx([9.0, 7.0, 26.0], abs=1e-14)          # second order: q + T qdot + T^2 u / 2
    assert out[2] == pytest.approx([np.exp(-0.1)] * 2, rel=1e-9)
    assert out[3][0] == pytest.approx(6e-7, rel=1e-6) and out[3][1] == registry.END_REASONS.index("converged")
    assert out[4][:3] == pytest.approx([np.pi / 2, 2.0, 1.0], abs=1e-12)   # a quarter circle of radius 1
    assert out[4][3] == pytest.approx(np.pi / 2, rel=1e-3)               # its length, by 64 chords
    assert out[5] == [0.0, 0.0, 0.0]                                      # a 2-input command shortened to a stop

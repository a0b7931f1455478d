"""The navservo command line: ``navservo COMMAND --help`` explains each command."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path


def _default_generated_dir() -> Path:
    """generated/ of the source tree: beside derive/ in a development install, else ./generated."""
    here = Path(__file__).resolve().parent.parent / "generated"
    return here if (here.parent / "derive").is_dir() else Path("generated")


def cmd_generate(args) -> int:
    from navservo.derive import codegen
    from navservo.parallel import Status

    out = Path(args.dir)
    if args.check and not (out / codegen.MANIFEST).is_file():
        print(f"navservo generate: {out}: no generated code to check here (no {codegen.MANIFEST}): --check compares "
              "a source checkout's generated/ folder (--dir names it)", file=sys.stderr)
        return 2
    status = Status(f"navservo generate{' --check' * args.check}")
    status("deriving with SymPy and generating with CasADi")
    if args.check:
        t0 = time.perf_counter()
        problems = codegen.check(out)
        status.clear()
        for p in problems:
            print(p)
        if problems:
            print(f"generated/ is stale: run `navservo generate` ({len(problems)} problem(s))", file=sys.stderr)
            return 1
        print(f"{out}: up to date ({time.perf_counter() - t0:.1f} s)")
        return 0
    t0 = time.perf_counter()
    files = codegen.generate(out)
    status.clear()
    for f in files:
        print(f"wrote {f}")
    print(f"derived and generated in {time.perf_counter() - t0:.1f} s; rebuild the extension (in a source checkout: "
          "`pip install -e .`)")
    return 0


def cmd_verify(args) -> int:
    from navservo.derive import verify

    return 0 if verify.run(points=args.points, seed=args.seed) else 1


def cmd_demo(args) -> int:
    from navservo import demo

    t0 = time.perf_counter()
    if args.se3:
        import numpy as np

        ctrl, H0, run, paths = demo.run_se3(args.out)
        turned = np.degrees(np.arccos(np.clip((np.trace(H0[:3, :3] @ ctrl.goal[:3, :3].T) - 1) / 2, -1, 1)))
        print(f"sphere target (radius {ctrl.target.radius:g}) from {tuple(np.round(H0[:3, 3], 3).tolist())}, "
              f"turned {turned:.0f} deg from the goal's rotation, to {tuple(np.round(ctrl.goal[:3, 3], 3).tolist())}")
        print(f"{'converged' if run.converged else 'NOT converged (' + run.reason + ')'}: final pose error "
              f"{run.final_error:.2e} at t = {run.t[-1]:.4g} s; phi from {run.phi[0]:.3f}, never rising: "
              f"{bool(np.all(np.diff(run.phi) <= 0))}")
        return _wrote(paths, t0, run.converged)
    hybrid, q0, traj, paths = demo.run(args.out)
    switches = ", ".join(f"{t:.4g}" for t in traj.switch_times) or "none"
    print(f"paper's triangle, goal edge {hybrid.goal_edge}, start q0 = ({q0[0]:.3f}, {q0[1]:.3f}, {q0[2]:.3f}) "
          f"with only edge {int(traj.mode[0])} in view")
    print(f"{'converged' if traj.converged else 'NOT converged (' + traj.reason + ')'}: final pose error "
          f"{traj.final_error:.2e} at t = {traj.t[-1]:.4g} {traj.time_unit}; {len(traj.switch_times)} switch(es) "
          f"at t = {switches}; edges used {' -> '.join(str(m) for m in dict.fromkeys(traj.mode.tolist()))}")
    return _wrote(paths, t0, traj.converged)


def _wrote(paths, t0: float, converged: bool) -> int:
    """A demo's last lines: the files it wrote and its time; exit 0 if it converged."""
    for p in paths:
        print(f"wrote {p}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0 if converged else 1


def _example_config(name: str = "triangle.toml") -> Path:
    return Path(__file__).resolve().parent / "examples" / name


def cmd_simulate(args) -> int:
    from navservo import config, plots
    from navservo.simulate import simulate

    try:
        table = config.read(args.config)
        run = config.se3_from_dict(table) if config.is_se3(table) else config.from_dict(table)
    except config.ConfigError as exc:
        print(f"navservo simulate: {args.config}: {exc}", file=sys.stderr)
        return 2
    if isinstance(run, config.SE3Run):
        return _simulate_se3(args, run)
    if run.q0 is None:
        print(f"navservo simulate: {args.config}: start.pose: required", file=sys.stderr)
        return 2
    traj = simulate(run.controller, run.q0, **run.options)
    paths = plots.write_run(run.controller, traj, args.out)
    switches = len(traj.switch_times) if traj.switch_times is not None else 0
    print(f"{traj.reason}: final pose error {traj.final_error:.2e} at t = {traj.t[-1]:.4g} {traj.time_unit}, "
          f"{switches} switch(es)")
    for p in paths:
        print(f"wrote {p}")
    return 0 if traj.converged else 1


def _simulate_se3(args, run) -> int:
    """`navservo simulate` of an SE(3) configuration: the run, its figures and samples (navservo.plots_se3)."""
    from navservo import plots_se3, se3

    if run.H0 is None:
        print(f"navservo simulate: {args.config}: start.position: required", file=sys.stderr)
        return 2
    traj = se3.simulate(run.controller, run.H0, **run.options)
    paths = plots_se3.write_run(run.controller, traj, args.out)
    print(f"{traj.reason} ({traj.plant}): final pose error {traj.final_error:.2e} at t = {traj.t[-1]:.4g} s")
    for p in paths:
        print(f"wrote {p}")
    return 0 if traj.converged else 1


def cmd_sweep(args) -> int:
    from navservo import config, sweep

    path = args.config or _example_config()
    try:
        run = config.load(path)
    except config.ConfigError as exc:
        print(f"navservo sweep: {path}: {exc}", file=sys.stderr)
        return 2
    md, paths = sweep.run(run, args.out, n=args.n, grid=args.grid, progress=not args.quiet, workers=args.workers,
                          scheduler=args.scheduler)
    print(md, end="")
    for p in paths:
        print(f"wrote {p}")
    return 0


def cmd_compare(args) -> int:
    from navservo import compare, registry

    t0 = time.perf_counter()
    controller = compare.default_controller()
    if args.config:
        from navservo import config

        try:
            controller, ignored = config.load_problem(args.config)
        except config.ConfigError as exc:
            print(f"navservo compare: {args.config}: {exc}", file=sys.stderr)
            return 2
    plants = args.plant or list(registry.SERVO_PLANTS)
    limits: dict = {}
    unicycle: dict = {}
    keys: list[str] = []
    if args.config:
        try:
            limits = config.compare_limits(args.config)
            if "unicycle" in plants:
                unicycle, keys = config.compare_unicycle(args.config)
        except config.ConfigError as exc:
            print(f"navservo compare: {args.config}: {exc}", file=sys.stderr)
            return 2
        ignored = [f"[{s}]" for s in ignored if not (s == "plant" and unicycle)] + keys
        if ignored:
            print(f"navservo compare: {args.config}: ignoring {', '.join(ignored)} (the comparison runs its "
                  "own starts, plants and perturbations; with --plant unicycle it reads [plant] camera and mount)",
                  file=sys.stderr)
    limits.update({k: v for k, v in (("time_limit", args.time_limit), ("settle", args.settle)) if v is not None})
    result = compare.compare(controller, args.n, seed=args.seed, workers=args.workers, progress=not args.quiet,
                             scheduler=args.scheduler, plants=plants, **limits, **unicycle)
    paths = compare.write_all(controller, result, args.out)
    print(result.to_markdown(perturbations=["none"]), end="")
    found = result.example()
    if found is None:
        print("no start where a classical law loses a feature and the navigation function converges")
    else:
        (law, plant, pert), _ = found
        print(f"example: {law} loses a feature where nf converges ({plant}, perturbation {pert})")
    for p in paths:
        print(f"wrote {p}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_bench(args) -> int:
    from navservo.derive import bench

    bench.run(n=args.n, repeats=args.repeats, json_path=args.json)
    return 0


def cmd_compare_se3(args) -> int:
    from navservo import compare_se3, config

    t0 = time.perf_counter()
    try:
        camera, target, goal, options = compare_se3.load_problem(args.config)
    except config.ConfigError as exc:
        print(f"navservo compare-se3: {args.config}: {exc}", file=sys.stderr)
        return 2
    if args.time_limit is not None:
        options["time_limit"] = args.time_limit
    result = compare_se3.compare_se3(camera, target, goal, args.n, seed=args.seed, workers=args.workers,
                                     progress=not args.quiet, scheduler=args.scheduler, **options)
    paths = compare_se3.write_tables(camera, target, goal, result, args.out)
    print(result.to_markdown(perturbations=["none", "rotation 180"]), end="")
    print(f"wrote {', '.join(str(p) for p in paths)} in {time.perf_counter() - t0:.0f} s")
    return 0


def cmd_compare_polygon(args) -> int:
    from navservo import compare, demo, results

    t0 = time.perf_counter()
    if args.config:
        from navservo import config

        try:
            _, hybrid, _ = config.load_polygon(args.config, "the polygon comparison")
        except config.ConfigError as exc:
            print(f"navservo compare-polygon: {args.config}: {exc}", file=sys.stderr)
            return 2
    else:
        hybrid, _ = demo.demo_problem()
    result = compare.compare_polygon(hybrid, args.n, seed=args.seed, workers=args.workers, progress=not args.quiet,
                                     scheduler=args.scheduler)
    with results.staged(args.out) as stage:
        names = [result.to_csv(stage / "polygon.csv").name,
                 results.write_atomic(stage / "polygon.md", compare.polygon_report(hybrid, result).encode()).name]
    print(result.to_markdown(), end="")
    for name in names:
        print(f"wrote {Path(args.out) / name}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_robot(args) -> int:
    from navservo import robot
    from navservo._checks import ParameterError
    from navservo.options import Options

    t0 = time.perf_counter()
    if args.se3 or args.config:
        from navservo import config

        try:
            table = config.read(args.config) if args.config else None
        except config.ConfigError as exc:
            print(f"navservo robot: {args.config}: {exc}", file=sys.stderr)
            return 2
        if args.se3 or (table is not None and config.is_se3(table)):
            return _robot_se3(args, table, t0)
    if args.config:
        from navservo import config

        try:
            if args.plant:
                raise config.ConfigError("--plant: with CONFIG the plant is its [plant] kind")
            run, hybrid, cfg = config.load_polygon(args.config, "the robot")
            if run.q0 is None:
                raise config.ConfigError("start.pose: the robot needs a start pose")
            table = dict(cfg.get("robot", {}))
            if "rate" in cfg.get("plant", {}):
                table["rate"] = cfg["plant"]["rate"]
            try:                                # the schema's [robot] keys are RobotOptions' fields
                options = robot.RobotOptions(**table)
            except ParameterError as exc:       # names the option: plant.rate, or a [robot] key
                raise config.ConfigError(f"{'plant' if exc.parameter == 'rate' else 'robot'}.{exc}") from None
            q0, plant = run.q0, run.options.get("plant", Options.plant)
        except config.ConfigError as exc:
            print(f"navservo robot: {args.config}: {exc}", file=sys.stderr)
            return 2
    else:
        hybrid, q0 = robot.default_problem()
        options, plant = robot.RobotOptions(), args.plant or Options.plant
    try:
        result = robot.run(hybrid, q0, plant=plant, options=options)
    except ValueError as exc:               # names the option (a [robot] key) or the model's problem
        where = f"{args.config}: " if args.config else ""
        key = "robot." if getattr(exc, "parameter", None) in robot.OPTION_NAMES else ""
        print(f"navservo robot: {where}{key}{exc}", file=sys.stderr)
        return 2
    except (RuntimeError, ImportError) as exc:
        print(f"navservo robot: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    for p in robot.write(hybrid, result, args.out):
        print(f"wrote {p}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0 if result.converged else 1


def _robot_se3(args, table: dict | None, t0: float) -> int:
    """`navservo robot --se3`: the SE(3) image servo on the painted sphere in MuJoCo (navservo.robot_se3)."""
    from navservo import config, robot_se3
    from navservo._checks import ParameterError

    where = f"navservo robot: {args.config}: " if args.config else "navservo robot: "
    if table is not None and args.plant:
        print(f"{where}--plant: with CONFIG the plant is its [plant] kind", file=sys.stderr)
        return 2
    plant = args.plant or "first-order"
    try:
        if table is None:
            run = config.load_se3(_example_config("sphere.toml"))
        elif not config.is_se3(table):
            raise config.ConfigError("not an SE(3) configuration (it needs [target], or camera.kind = \"pinhole\")")
        else:
            run = config.se3_from_dict(table)
        if run.H0 is None:
            raise config.ConfigError("start.position: the robot needs a start pose")
        if table is not None:
            plant = "second-order" if "qdot0" in run.options else "first-order"
            if any(run.options.get("qdot0", ())):
                raise config.ConfigError("start.twist: the robot starts at rest")
        try:
            options = robot_se3.SE3RobotOptions(**run.robot)
        except ParameterError as exc:
            raise config.ConfigError(f"robot.{exc}") from None
    except config.ConfigError as exc:
        print(f"{where}{exc}", file=sys.stderr)
        return 2
    try:
        result = robot_se3.run(run.controller, run.H0, plant=plant, options=options, damping=run.options.get("damping"))
    except ValueError as exc:
        print(f"{where}{exc}", file=sys.stderr)
        return 2
    except (RuntimeError, ImportError) as exc:
        print(f"navservo robot: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    for p in robot_se3.write(run.controller, result, args.out):
        print(f"wrote {p}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0 if result.converged else 1


def seconds(positive: bool):
    """An argparse type: a finite number of seconds, > 0 (positive) or >= 0."""
    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
        if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
            raise argparse.ArgumentTypeError(f"must be finite and {'> 0' if positive else '>= 0'}, got {text}")
        return value
    return check


def at_least(least: int):
    """An argparse type: a whole number >= least (the error names the flag)."""
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"must be at least {least}, got {value}")
        return value
    return check


def out_dir(text: str) -> Path:
    """An argparse type: a folder that exists or can be made, checked before any work by making (and
    removing) a folder in it or in its nearest existing parent, as the run's writers will (this also
    catches read-only and virtual file systems such as /sys and /proc, whatever their permission bits say)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder, got an empty name")
    path = Path(text)
    probe = path
    while not probe.exists():
        probe = probe.parent
    if probe == path and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} exists and is not a folder")
    if not probe.is_dir():
        raise argparse.ArgumentTypeError(f"cannot make or write {text}: {probe} is not a writable folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".navservo-probe-", dir=probe))
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot make or write {text}: no folder can be made in {probe} "
                                         f"({exc.strerror})") from None
    return path


def out_file(text: str) -> Path:
    """An argparse type: a file to write, checked before any work: not a folder, in a folder that exists or
    can be made and is writable (``out_dir``)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a file name, got an empty name")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    out_dir(str(path.parent))
    return path


def _add_out(parser) -> None:
    parser.add_argument("--out", default="navservo-out", type=out_dir, metavar="DIR",
                        help="output folder (default: %(default)s)")


def _add_quiet(parser) -> None:
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def scheduler_arg(text: str) -> str:
    from navservo.parallel import SchedulerError, scheduler_name

    try:
        name = scheduler_name(text)
    except SchedulerError as exc:
        raise argparse.ArgumentTypeError(exc.reason) from None
    if name != "threads":
        import importlib.util

        if importlib.util.find_spec("distributed") is None:
            raise argparse.ArgumentTypeError('a Dask cluster needs Dask: pip install "navservo[cluster]"')
    return name


def _add_comparison_flags(parser, seed: str) -> None:
    """--n, --seed, --out, --workers, --quiet and --scheduler of a comparison."""
    parser.add_argument("--n", type=at_least(1), default=2000, help="starts per plant (default: %(default)s)")
    parser.add_argument("--seed", type=at_least(0), default=0, help=f"{seed} (default: %(default)s)")
    _add_out(parser)
    _add_workers(parser)
    _add_quiet(parser)
    _add_scheduler(parser)


def _add_workers(parser) -> None:
    parser.add_argument("--workers", type=at_least(1), default=2,
                        help="threads, or processes of a local cluster (default: %(default)s)")


def _add_scheduler(parser) -> None:
    parser.add_argument("--scheduler", type=scheduler_arg, default=None, metavar="WHERE",
                        help='where the runs execute: "threads" (the embedded pool, the default), "processes" (a '
                             "local Dask cluster of --workers processes) or a Dask scheduler's address, "
                             "tcp://HOST:PORT (default: $DASK_SCHEDULER_ADDRESS if set, else threads); results "
                             "are the same bit for bit")


def build_parser() -> argparse.ArgumentParser:
    from navservo import registry
    from navservo.options import Options

    p = argparse.ArgumentParser(prog="navservo", description=__doc__.splitlines()[0] + "\n\n"
                                "Image-based visual servoing of a planar rigid body with navigation "
                                "functions (Cowan & Koditschek).",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    from navservo import __version__
    p.add_argument("--version", action="version", version=f"navservo {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = sub.add_parser("demo", help="the main job: the paper's triangle servoed to its goal, with pictures",
                       description="Run the hybrid image-based servo on the paper's triangle from a pose where "
                                   "only an edge other than the goal edge is in view, so it must switch "
                                   "controllers. Writes workspace.png, image_plane.png, phi.png, motion.gif "
                                   "and the trajectory (.npz, .csv) to DIR, and prints a summary.")
    d.add_argument("--se3", action="store_true",
                   help="six degrees of freedom instead: the sphere target servoed from a start turned 170 deg "
                        "about the optical axis; writes path3d.png, image_plane.png, phi.png and trajectory.npz")
    _add_out(d)
    d.set_defaults(run=cmd_demo, needs=("plot",))

    s = sub.add_parser("simulate", help="simulate the run a TOML configuration describes, with figures",
                       description="Simulate the camera, body (polygon or single edge), goal, start, plant and "
                                   "controller options of CONFIG.toml (documented example: "
                                   f"{_example_config()}). Writes the trajectory (.npz, .csv) and the figures "
                                   "to DIR. A configuration with [camera] kind = \"pinhole\" and a [target] runs "
                                   "a sphere target in six degrees of freedom (documented example: "
                                   f"{_example_config('sphere.toml')}), writing trajectory.npz, path3d.png, "
                                   "image_plane.png and phi.png. An invalid configuration gets an error naming "
                                   "the key, before any work.")
    s.add_argument("config", metavar="CONFIG.toml")
    _add_out(s)
    s.set_defaults(run=cmd_simulate, needs=("plot",))

    w = sub.add_parser("sweep", help="Monte Carlo over starts: a summary table and a domain-of-attraction map",
                       description="Run the configuration's controller from N random starts with some edge in "
                                   "view (its [sweep] section: n, seed, box; default the shipped triangle "
                                   "example), then over x-y grids at a few fixed theta. Writes summary.csv, "
                                   "summary.md and domain_of_attraction.png to DIR.")
    w.add_argument("config", nargs="?", metavar="CONFIG.toml", help="default: the shipped triangle example")
    w.add_argument("--n", type=at_least(1), help="number of random starts (default: sweep.n of the config, or 200)")
    w.add_argument("--grid", type=at_least(2), help="points per axis of each map slice (default: sweep.grid, or 24)")
    _add_out(w)
    _add_workers(w)
    _add_quiet(w)
    _add_scheduler(w)
    w.set_defaults(run=cmd_sweep, needs=("plot",))

    c = sub.add_parser("compare", help="the navigation-function servo against classical IBVS and PBVS, measured",
                       description="Run navservo's navigation-function law (nf), the paper's (nf-paper), IBVS "
                                   "with the current, desired and mean interaction matrix, and PBVS, on the "
                                   "first- and second-order plants of a single-edge problem (CONFIG.toml, or "
                                   "the default: f = 1, alpha = 45 deg, features (-0.5, 0, 0.5), goal (0, 0, 3)), "
                                   "from the same N seeded starts in V, nominally "
                                   "and under each perturbation (wrong focal length or feature spacing, image "
                                   "noise, 30 and 10 Hz sampling, one or two frames of delay, a command limit). "
                                   "Writes comparison.csv, comparison.md (laws, gains, settings and the table), "
                                   "success.png and, if one exists, example.png: a start where a classical law "
                                   "loses a feature and the navigation function converges. About 3.5 minutes "
                                   "per 1000 starts on 2 cores.")
    c.add_argument("config", nargs="?", metavar="CONFIG.toml",
                   help="the problem: [camera], [body] features and frame, [goal] pose, [controller] k, blowup, "
                        "metric (the keys of navservo simulate; default: the problem above)")
    _add_comparison_flags(c, "random seed of starts and noise")
    c.add_argument("--time-limit", type=seconds(True), default=None, metavar="SECONDS",
                   help="each run's time limit (default: 50 times the fastest law's nominal median on each plant, "
                        "from a pilot of the nominal rows); a tenth of it waiting at rest is \"stopped\", a fifth "
                        "in which its least error does not fall fast enough to reach the tolerance in time "
                        "\"no progress\"")
    c.add_argument("--plant", action="append", choices=registry.IMAGE_SERVO_PLANTS, default=None,
                   help="a plant to run, repeatable (default: first-order and second-order); unicycle: a "
                        "differential-drive base (its camera and mount those of CONFIG's [plant], by default on "
                        "board at the axle), the laws that drive it (nf: the hybrid, nf-down: its projected "
                        "gradient alone, ibvs-current, polar) and its perturbations \"mount 2 deg\" and "
                        "\"speed gain +10%%\"")
    c.add_argument("--settle", type=seconds(False), default=None, metavar="SECONDS",
                   help="a sampled run has converged once within tolerance this long (default: 1; 0: the first "
                        "frame within); --time-limit and --settle override [compare] of CONFIG.toml")
    c.set_defaults(run=cmd_compare, needs=("plot",))

    c3 = sub.add_parser("compare-se3", help="the SE(3) navigation-function servo against IBVS and PBVS, measured",
                        description="Run navservo's SE(3) law (nf), the same phi in the identity metric (nf-paper), "
                                    "IBVS on the sphere target's six image features with the current, desired and "
                                    "mean interaction matrix, and PBVS, and nf and PBVS on a pose filter over the "
                                    "frames (nf-ekf, pbvs-ekf), first order, from the same N seeded starts "
                                    "uniform over V, nominally and under each perturbation (focal +-10%, radius "
                                    "+10%, 30 Hz, a frame of delay, image noise 0.001 and 0.003, and rotation 180: "
                                    "the goal turned 150-180 deg about the optical axis). Writes comparison.csv "
                                    "and comparison.md with navservo compare's columns. The runs go to --workers local "
                                    "processes, or with --scheduler to Dask (the loop is compiled: --n 2000 takes "
                                    "minutes); the report gives its run time.")
    c3.add_argument("config", nargs="?", metavar="CONFIG.toml",
                    help="the problem: [camera] kind = \"pinhole\", focal_length, half_angle; [target] kind = "
                         "\"sphere\", radius, point, tangent; [goal] position, rotation (axis times angle); "
                         "[compare] time_limit, vmax, wmax (the body's speed limits, every law's; default 1 m/s, "
                         "1 rad/s) (default: f = 600, alpha = 0.5, a 0.1 sphere 1 ahead)")
    _add_comparison_flags(c3, "random seed of starts and noise")
    c3.add_argument("--time-limit", type=seconds(True), default=None, metavar="SECONDS",
                    help="each run's time limit (default: 50 times the fastest law's nominal median, from a pilot)")
    c3.set_defaults(run=cmd_compare_se3, needs=())

    cp = sub.add_parser("compare-polygon", help="the hybrid servo against single-edge laws on the goal edge alone",
                       description="Run the hybrid servo of a polygon (CONFIG.toml with a [body] polygon, or the "
                                   "default: the demo's triangle, goal edge 0 head-on at 4) and every single-edge "
                                   "law (nf, nf-paper, IBVS with the current, desired and mean L, PBVS) on the "
                                   "goal edge alone, on the first- and second-order plants, from the same N "
                                   "seeded starts uniform over the poses where some edge is in view; a "
                                   "single-edge law cannot act where the goal edge is not in view. Writes "
                                   "polygon.csv and polygon.md. About 35 s per 1000 starts on 2 cores.")
    cp.add_argument("config", nargs="?", metavar="CONFIG.toml",
                   help="the problem: [camera], [body] polygon, [goal], [controller] (the keys of navservo simulate)")
    _add_comparison_flags(cp, "random seed of the starts")
    cp.set_defaults(run=cmd_compare_polygon)

    r = sub.add_parser("robot", help="the image servo on a simulated robot in MuJoCo, through rendered images",
                       description="Build a MuJoCo model of the polygon (an extruded prism on actuated x, y and "
                                   "theta joints, coloured stripes at its features) and its camera, and servo it "
                                   "from rendered camera frames: features detected from pixels, the image servo "
                                   "at the camera's rate, commands to velocity servos (first order) or as joint "
                                   "forces (second order). Default: the demo's triangle from the demo's start. "
                                   "Writes robot.npz and robot.csv (time, MuJoCo's pose, measured features, "
                                   "command, acting edge) and robot.gif (camera view over a top view); prints "
                                   "whether it converged and the physical time. Exit status 1 if it did not. "
                                   "Needs navservo[robot]; headless it renders with EGL (MUJOCO_GL=egl).")
    r.add_argument("config", nargs="?", metavar="CONFIG.toml",
                   help="[camera], [body] polygon, [goal], [start] pose, [plant] order and rate, [controller], and "
                        "[robot]: width_px, height_px, thickness, density, joint_damping, force_limit, "
                        "time_constant, t_max, tolerance_px, frames")
    r.add_argument("--plant", choices=registry.SERVO_PLANTS, default=None,
                   help=f"without CONFIG: velocity servos or joint forces (--se3: forces and torques) (default: "
                        f"{Options.plant})")
    r.add_argument("--se3", action="store_true",
                   help="six degrees of freedom: the painted sphere on a free body before a fixed camera, zeta "
                        "detected from each frame (navservo.sphere_image), the SE(3) image servo's twist tracked by "
                        "velocity servos; CONFIG is an SE(3) configuration (default: the shipped sphere.toml, its "
                        "start) with [robot]: width_px, rate, density, time_constant, force_limit, law, vmax, wmax, "
                        "t_max, tolerance_px, frames. Writes robot.npz, robot.csv (time, MuJoCo's pose, detected "
                        "zeta, twist, status, in view) and robot.gif (the frame beside the 3-D path). An SE(3) "
                        "CONFIG needs no --se3")
    _add_out(r)
    r.set_defaults(run=cmd_robot, needs=("robot", "plot"))

    b = sub.add_parser("bench", help="benchmark phi and grad phi against every other way to evaluate them",
                       description="In one run, on the same states and parameters: navservo single calls and "
                                   "batches, the generated C in a pure C loop, SymPy lambdify (math, numpy), "
                                   "SymEngine's LLVM Lambdify (if installed), casadi.Function (single, map), the "
                                   "simulator, generate and compile times, and instruction counts. Prints a table "
                                   "of figures and ratios to navservo; medians over repeats.")
    b.add_argument("--json", metavar="FILE", type=out_file, help="also write every figure to FILE as JSON")
    b.add_argument("--n", type=at_least(10), default=100_000, help="states in a batch (default: %(default)s)")
    b.add_argument("--repeats", type=at_least(1), default=5, help="repeats per figure (default: %(default)s)")
    b.set_defaults(run=cmd_bench, needs=("derive",))

    g = sub.add_parser("generate", help="derive phi and its gradient with SymPy and regenerate generated/ with CasADi",
                       description="Derive phi o b o c o psi and its gradient with SymPy, generate C with CasADi, "
                                   "render the extension glue, and write generated/ with its manifest. "
                                   "Rebuild the extension afterwards (pip install -e .).")
    g.add_argument("--check", action="store_true",
                   help="do not write; exit 1 and name the files that differ if generated/ is stale")
    g.add_argument("--dir", default=str(_default_generated_dir()), type=out_dir,
                   help="the generated/ folder (default: %(default)s)")
    g.set_defaults(run=cmd_generate, needs=("derive",))

    v = sub.add_parser("verify", help="prove or check every claim the controller rests on",
                       description="Prove symbolically, or check at random states against 50-digit "
                                   "evaluations, the claims the controller rests on: (1) det Dc, (2) Facts "
                                   "B.1-B.2, (3) the inverse c^-1, (4) the stable forms and the chain rule, (5) the "
                                   "compiled code, (6) the Hessian at the goal, (7) the image metric and its "
                                   "first-order law, (8) the second-order image law's energy, (9) the image "
                                   "servo's held command in discrete time, (10) the image law's descent under a "
                                   "wrong camera model, (11) the unicycle's field (no slip, full rank), its "
                                   "projected law and the second-order base's energy, (12) the sphere target's model "
                                   "coordinates (a diffeomorphism of V onto the model space, SE(3)), (13) the SE(3) "
                                   "navigation function's critical points and its first-order law, (14) the SE(3) "
                                   "second-order law's energy. One line per claim; exit 1 if any fails.")
    v.add_argument("--points", type=at_least(20), default=10_000,
                   help="random visible states for the compiled-code check (default: %(default)s)")
    v.add_argument("--seed", type=at_least(0), default=0, help="random seed (default: %(default)s)")
    v.set_defaults(run=cmd_verify, needs=("derive",))
    return p


#: The optional extras a command needs: extra -> (the modules it provides, what it is for).
EXTRAS = {"plot": (("matplotlib",), "figures"),
          "derive": (("sympy", "casadi", "jinja2"), "the symbolic derivation and its code generation"),
          "robot": (("mujoco",), "the simulated robot")}


def missing_extra(args) -> str | None:
    """The message for a command whose extra is not (wholly) installed (``pip install .`` alone is the runtime)."""
    import importlib.util

    for extra in getattr(args, "needs", ()):
        modules, what = EXTRAS[extra]
        for module in modules:
            if importlib.util.find_spec(module) is None:
                return (f"navservo {args.command}: needs {module} for {what}, which a runtime-only install lacks; "
                        f'install it with pip install "navservo[{extra}]"')
    return None


def _interrupted(exc: BaseException | None) -> bool:
    """Whether exc was raised while a KeyboardInterrupt was being handled (numpy's zip writer, interrupted,
    raises ValueError from its own close)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__context__
    return False


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    missing = missing_extra(args)
    if missing:
        print(missing, file=sys.stderr)
        return 2
    from navservo.parallel import SchedulerError

    try:
        return args.run(args)
    except SchedulerError as exc:         # unreachable or lost: a run writes its files only when it has finished
        print(f"{chr(10) * sys.stderr.isatty()}navservo {args.command}: --{exc}; nothing was written", file=sys.stderr)
        return 2
    except IsADirectoryError as exc:      # a folder where a run's file goes (results.staged): none moved
        print(f"navservo {args.command}: --out {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:             # every writer stages or renames, so nothing half-written stays
        print("\nnavservo: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:              # a library's cleanup failing on the way out of Ctrl-C is still Ctrl-C
        if not _interrupted(exc):
            raise
        print("\nnavservo: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:               # `navservo ... | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())

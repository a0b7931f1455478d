"""The navservo command line: ``navservo COMMAND --help`` explains each command."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _default_generated_dir() -> Path:
    """generated/ of the source tree: beside derive/ in a development install, else ./generated."""
    here = Path(__file__).resolve().parent.parent / "generated"
    return here if (here.parent / "derive").is_dir() else Path("generated")


def cmd_generate(args) -> int:
    from navservo.derive import codegen

    out = Path(args.dir)
    if args.check:
        t0 = time.perf_counter()
        problems = codegen.check(out)
        for p in problems:
            print(p)
        if problems:
            print(f"generated/ is stale: run `navservo generate` ({len(problems)} problem(s))", file=sys.stderr)
            return 1
        print(f"{out}: up to date ({time.perf_counter() - t0:.1f} s)")
        return 0
    t0 = time.perf_counter()
    files = codegen.generate(out)
    for f in files:
        print(f"wrote {f}")
    print(f"derived and generated in {time.perf_counter() - t0:.1f} s; rebuild with `pip install -e .`")
    return 0


def cmd_verify(args) -> int:
    from navservo.derive import verify

    return 0 if verify.run(points=args.points, seed=args.seed) else 1


def cmd_demo(args) -> int:
    from navservo import demo

    t0 = time.perf_counter()
    hybrid, q0, traj, paths = demo.run(args.out)
    switches = ", ".join(f"{t:.4g}" for t in traj.switch_times) or "none"
    print(f"paper's triangle, goal edge {hybrid.goal_edge}, start q0 = ({q0[0]:.3f}, {q0[1]:.3f}, {q0[2]:.3f}) "
          f"with only edge {int(traj.mode[0])} in view")
    print(f"{'converged' if traj.converged else 'NOT converged (' + traj.reason + ')'}: final pose error "
          f"{traj.final_error:.2e} at t = {traj.t[-1]:.4g} s (flow clock); {len(traj.switch_times)} switch(es) "
          f"at t = {switches}; edges used {' -> '.join(str(m) for m in dict.fromkeys(traj.mode.tolist()))}")
    for p in paths:
        print(f"wrote {p}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0 if traj.converged else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="navservo", description=__doc__.splitlines()[0] + "\n\n"
                                "Image-based visual servoing of a planar rigid body with navigation "
                                "functions (Cowan & Koditschek).",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = sub.add_parser("demo", help="the main job: the paper's triangle servoed to its goal, with pictures",
                       description="Run the hybrid image-based servo on the paper's triangle from a pose where "
                                   "only an edge other than the goal edge is in view, so it must switch "
                                   "controllers. Writes workspace.png, image_plane.png, phi.png, motion.gif "
                                   "and the trajectory (.npz, .csv) to DIR, and prints a summary.")
    d.add_argument("--out", default="navservo-out", metavar="DIR", help="output folder (default: %(default)s)")
    d.set_defaults(run=cmd_demo)

    g = sub.add_parser("generate", help="derive phi and its gradient with SymPy and regenerate generated/ with CasADi",
                       description="Derive phi o b o c o psi and its gradient with SymPy, generate C with CasADi, "
                                   "render the extension glue, and write generated/ with its manifest. "
                                   "Rebuild the extension afterwards (pip install -e .).")
    g.add_argument("--check", action="store_true",
                   help="do not write; exit 1 and name the files that differ if generated/ is stale")
    g.add_argument("--dir", default=str(_default_generated_dir()),
                   help="the generated/ folder (default: %(default)s)")
    g.set_defaults(run=cmd_generate)

    v = sub.add_parser("verify", help="prove or check every claim the controller rests on",
                       description="Prove symbolically, or check at random states against 50-digit "
                                   "evaluations, the facts the controller rests on: det Dc, Facts B.1-B.2, "
                                   "the inverse c^-1, the stable forms and the chain rule, the compiled code, "
                                   "and the Hessian at the goal. One line per claim; exit 1 if any fails.")
    v.add_argument("--points", type=int, default=10_000,
                   help="random visible states for the compiled-code check (default: %(default)s)")
    v.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    v.set_defaults(run=cmd_verify)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

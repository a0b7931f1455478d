"""Run the navservo benchmark without the CLI: python benchmarks/bench.py [--json FILE]."""

import argparse

from navservo.derive import bench

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=bench.__doc__.splitlines()[0])
    p.add_argument("--json")
    p.add_argument("--n", type=int, default=100_000)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    bench.run(n=a.n, repeats=a.repeats, json_path=a.json)

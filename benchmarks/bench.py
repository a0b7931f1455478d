"""Run the navservo benchmark without the CLI: python benchmarks/bench.py [--json FILE] [--out docs/results].

With --out, the printed table is also written as DIR/bench.md (the documentation's Performance page
includes it), under the command and the commit that made it.
"""

import argparse
import io
from pathlib import Path

from navservo.derive import bench
from navservo.results import provenance

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=bench.__doc__.splitlines()[0])
    p.add_argument("--json")
    p.add_argument("--n", type=int, default=100_000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--out", help="also write the table as OUT/bench.md")
    a = p.parse_args()
    table = io.StringIO()
    bench.run(n=a.n, repeats=a.repeats, json_path=a.json, out=table)
    print(table.getvalue(), end="")
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench.md").write_text(f"# navservo bench\n\n{provenance()}, on the machine that wrote it (noisy: "
                                      f"compare ratios within a run).\n\n```text\n{table.getvalue()}```\n")
        print(f"wrote {out / 'bench.md'}")

"""Cost of the state's re-sort at a neighbour-list rebuild (``State.permute``).

Usage::

    python benchmarks/bench_permute.py [--threads 1,2] [--base-src B/src] [--rounds 2]

At every rebuild the particles are re-sorted into cell order, which gathers
each of the state's eleven per-particle arrays. This times ``permute`` on the
state of two shipped examples (the Quickstart, 3 136 particles, and the 3D
uniaxial example, 64 000) with a reversed order (every row moves), the best
of 5 repetitions of 20 calls, in a fresh process per build and thread count,
alternating the builds for ``--rounds`` rounds. It prints microseconds per
call and particle-rows per second, and writes
``benchmarks/results/bench_permute.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLES = ("simple_shear.toml", "uniaxial_extension_3d.toml")

CHILD = r"""
import json, sys, time, warnings
import numpy as np
warnings.simplefilter("ignore")
from vrheo.experiment.core import Experiment
st = Experiment.from_file(sys.argv[1]).sim.state
order = np.arange(st.n)[::-1].copy()
st.permute(order)  # compile or load the kernels
best = 1e9
for _ in range(5):
    t = time.perf_counter()
    for _ in range(20):
        st.permute(order)
    best = min(best, (time.perf_counter() - t) / 20)
print(json.dumps({"n": st.n, "permute_s": best}))
"""


def one(example: str, threads: int, src: Path) -> dict:
    """``permute`` timed in a fresh process with the build in ``src``."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-c", CHILD, str(ROOT / "examples" / example)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--base-src", default=None, help="src/ of a build to compare")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_permute.json"))
    args = ap.parse_args()
    builds = {"this": ROOT / "src"}
    if args.base_src:
        builds = {"base": Path(args.base_src), **builds}
    best: dict[str, dict] = {}
    for _ in range(args.rounds):
        for ex in EXAMPLES:
            for t in (int(x) for x in args.threads.split(",")):
                for name, src in builds.items():
                    r = one(ex, t, src)
                    key = f"{ex} {t} threads {name}"
                    if key not in best or r["permute_s"] < best[key]["permute_s"]:
                        best[key] = r
    for key, r in best.items():
        print(f"{key:48s} N = {r['n']:6d}: {1e6 * r['permute_s']:8.1f} us "
              f"({r['n'] / r['permute_s']:.3e} rows/s)")  # fmt: skip
    doc = {"benchmark": "bench_permute", "date": time.strftime("%Y-%m-%d %H:%M"),
           "rounds": args.rounds, "base_src": args.base_src, "best": best}  # fmt: skip
    Path(args.out).write_text(json.dumps(doc, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

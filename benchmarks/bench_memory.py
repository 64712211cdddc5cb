"""Memory per particle: the marginal peak RSS of the engine, 2D and 3D.

Usage::

    python benchmarks/bench_memory.py [--threads 2]

Each case runs in a fresh process: the paper fluid on a lattice (dx = 0.2,
dt = 1e-4), a few steps with at least one neighbour-list build, then the
peak resident set size. The marginal memory per particle is the difference
of the peak RSS of a large and a small box over the difference of their
particle numbers, so the interpreter, NumPy, Numba and the compiled kernels
(~180 MB) drop out. Writes ``benchmarks/results/bench_memory.json``.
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

CHILD = r"""
import json, resource
import vrheo as vr
dim, edge = {dim}, {edge}
box = vr.Box((edge,) * dim)
pos = vr.lattice_positions(box, 0.2)
n = pos.shape[0]
m = box.volume / n
st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, 1), mass=m)
del pos
fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0)
sim = vr.Simulation(st, fluid, dt=1e-4, seed=1)
sim.run(3)
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
nl = sim.nlist
print(json.dumps({{"n": n, "peak_rss_bytes": rss, "list_bytes": nl.memory_bytes,
                   "list_entries_per_particle": int(nl.start[-1]) / n,
                   "far_entries_per_particle": int(nl.fstart[-1]) / n}}))
"""

#: (dim, small edge, large edge): N = (edge / 0.2)^dim
CASES = ((2, 20.0, 200.0), (3, 6.2, 20.0))


def run(dim: int, edge: float, threads: int) -> dict:
    """One case in a fresh process."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = (
        str(HERE.parent / "src") + os.pathsep + env.get("PYTHONPATH", "")
    )
    res = subprocess.run(
        [sys.executable, "-c", CHILD.format(dim=dim, edge=edge)],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    """Run the cases, print the marginal bytes per particle, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_memory.json"))
    args = ap.parse_args()
    out = {}
    for dim, small, large in CASES:
        a, b = run(dim, small, args.threads), run(dim, large, args.threads)
        marginal = (b["peak_rss_bytes"] - a["peak_rss_bytes"]) / (b["n"] - a["n"])
        out[f"{dim}D"] = {
            "small": a,
            "large": b,
            "marginal_bytes_per_particle": marginal,
        }
        print(
            f"{dim}D N={a['n']} -> {b['n']}: {marginal:.0f} B/particle marginal "
            f"(list {b['list_bytes'] / b['n']:.0f} B, "
            f"{b['list_entries_per_particle']:.0f} entries/particle)",
            flush=True,
        )
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({
        "benchmark": "bench_memory", "threads": args.threads,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), "cases": out,
    }, indent=2))  # fmt: skip
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""Two builds of vrheo timed in one interleaved run (same machine, same minutes).

Usage::

    git worktree add /tmp/base <commit>
    python benchmarks/bench_interleaved.py --base-src /tmp/base/src --rounds 6

Each round runs a fresh child process of the base build, then one of this
build (``src/`` next to this file), each on ``--threads`` threads: the paper
fluid in 2D (N = 10 000) and 3D (N = 29 791), dt = 1e-4; per case one long
batch (300 steps in 2D, 60 in 3D) with every neighbour-list rebuild that falls
in it (``sustained``), then the fastest of 12 repeats of a short step batch
(often free of rebuilds) and of a core ``StressSampler`` call (a central box
of half the edge, one bin). Minima over rounds filter the noise of a
shared machine; the ratio this/base is printed and written with every raw
sample to ``benchmarks/results/bench_interleaved.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the child processes' set-up, shared with bench_force_modes.py and
#: bench_skin.py: the paper fluid on a lattice at rest (dt = 1e-4 unless
#: given), and the fastest of repeated calls
PAPER_FLUID_CHILD = r"""
import json, time
import vrheo as vr

def make(dim, edge, dt=1e-4, skin=None):
    box = vr.Box((edge,) * dim)
    pos = vr.lattice_positions(box, 0.2)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, 1), mass=m)
    fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0)
    return vr.Simulation(st, fluid, dt=dt, seed=1, skin=skin)

def best(f, reps=12):
    b = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        b = min(b, time.perf_counter() - t0)
    return b
"""
CHILD = (
    PAPER_FLUID_CHILD
    + r"""
from vrheo.measure.stress import StressSampler

out = {}
for dim, edge, steps, long in ((2, 20.0, 20, 300), (3, 6.2, 4, 60)):
    sim = make(dim, edge)
    sim.run(5)  # kernels loaded, first list built
    n = sim.state.n
    # sustained: one long batch with every list rebuild that falls in it
    t0 = time.perf_counter()
    sim.run(long)
    el = time.perf_counter() - t0
    out[f"{dim}D_sustained_particle_steps_per_s"] = n * long / el
    t = best(lambda: sim.run(steps)) / steps
    out[f"{dim}D_particle_steps_per_s"] = n / t
    s = StressSampler(((0.25 * edge,) * dim, (0.75 * edge,) * dim), 1, period=1)
    s.attach(sim)
    out[f"{dim}D_core_sample_fraction_of_step"] = best(lambda: s(sim)) / t
print(json.dumps(out))
"""
)


def child(src: Path, threads: int) -> dict[str, float]:
    """One timing child with ``src`` first on the path."""
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_NUM_THREADS": str(threads)}
    res = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True
    )
    if res.returncode:
        raise RuntimeError(res.stderr[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    """Run the rounds, print the summary, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base-src", required=True, help="src/ of the base build")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_interleaved.json"))
    args = ap.parse_args()
    srcs = {"base": Path(args.base_src).resolve(), "this": HERE.parent / "src"}
    raw: dict[str, list[dict[str, float]]] = {"base": [], "this": []}
    for r in range(args.rounds):
        for name, src in srcs.items():
            raw[name].append(child(src, args.threads))
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    keys = list(raw["base"][0])
    summary = {}
    for k in keys:
        # throughput: the best round; a cost fraction: the smallest
        pick = max if k.endswith("per_s") else min
        b, t = pick(x[k] for x in raw["base"]), pick(x[k] for x in raw["this"])
        summary[k] = {"base": b, "this": t, "this_over_base": t / b}
        print(f"{k:36s} base {b:10.4g}  this {t:10.4g}  this/base {t / b:.3f}")
    out = {
        "benchmark": "bench_interleaved",
        "base_src": str(srcs["base"]),
        "threads": args.threads,
        "rounds": args.rounds,
        "summary": summary,
        "raw": raw,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

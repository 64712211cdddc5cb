"""The force pass in each virial mode, two or more builds interleaved.

Usage::

    git worktree add /tmp/base <commit>
    python benchmarks/bench_force_modes.py --build base=/tmp/base/src \
        --build this=src --rounds 2 [--only-grid]

Each round runs a fresh child process of every build in turn (2 Numba
threads): the paper fluid in 2D (N = 10 000) and 3D (N = 29 791), dt = 1e-4,
and times, as the fastest of repeated calls on the same state, the density
pass, the force pass of an ordinary step (mode 0, density included), one
step, and the predictor's force pass with each fused virial the stress
samplers ask for: the whole box's total (mode 2, what Green-Kubo asks for),
the whole box by part (mode 1), the core by part (mode 3, one bin, the
central half of each edge) and 20 slabs along y (mode 4). It prints
milliseconds per call and particle-steps per second of the plain force pass;
the minimum over rounds filters the noise of a shared machine. Writes every
raw sample to ``benchmarks/results/bench_force_modes.json``.

This is the benchmark that measured the cost of the per-block row functions
(docs/performance.md, "Compile time").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from bench_interleaved import PAPER_FLUID_CHILD

HERE = Path(__file__).resolve().parent
CHILD = (
    PAPER_FLUID_CHILD
    + r"""
import os
from vrheo.measure.stress import BinGrid

only_grid = os.environ.get("BENCH_ONLY_GRID") == "1"
out = {}
for dim, edge in ((2, 20.0), (3, 6.2)):
    sim = make(dim, edge)
    sim.run(5)  # kernels loaded, first list built
    out[f"{dim}D_n"] = sim.state.n
    core = BinGrid(sim.L, dim, ((0.25 * edge,) * dim, (0.75 * edge,) * dim), 1)
    slabs = BinGrid(sim.L, dim, None, [1, 20] + ([1] if dim == 3 else []))
    modes = [(4, slabs)]
    if not only_grid:
        out[f"{dim}D_density_ms"] = 1e3 * best(sim.compute_density, 40)
        out[f"{dim}D_forces_ms"] = 1e3 * best(sim.compute_forces, 40)
        out[f"{dim}D_step_ms"] = 1e3 * best(lambda: sim.run(1), 40)
        modes = [(2, None), (1, None), (3, core)] + modes
    for mode, grid in modes:
        # the fused virial this mode's sampler would ask for, on every call
        sim._virial_request = lambda step, m=mode, g=grid: (m, g, False)
        sim.compute_forces(True)  # compile or load this mode's kernel
        out[f"{dim}D_mode{mode}_ms"] = 1e3 * best(lambda: sim.compute_forces(True), 20)
print(json.dumps(out))
"""
)


def child(src: Path, only_grid: bool) -> dict[str, float]:
    """One timing child with ``src`` first on the path, on 2 threads."""
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_NUM_THREADS": "2"}
    env["BENCH_ONLY_GRID"] = "1" if only_grid else "0"
    res = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True
    )
    if res.returncode:
        raise RuntimeError(res.stderr[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    """Run the rounds, print the table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", action="append", required=True, help="NAME=SRC")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--only-grid", action="store_true", help="mode 4 only")
    ap.add_argument("--out", default=str(HERE / "results" / "bench_force_modes.json"))
    args = ap.parse_args()
    builds = {b.split("=")[0]: Path(b.split("=", 1)[1]).resolve() for b in args.build}
    raw: dict[str, list[dict[str, float]]] = {k: [] for k in builds}
    for r in range(args.rounds):
        for name, src in builds.items():
            raw[name].append(child(src, args.only_grid))
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    summary: dict[str, dict[str, float]] = {}
    for key in raw[next(iter(builds))][0]:
        summary[key] = {k: min(x[key] for x in v) for k, v in raw.items()}
        cells = "  ".join(f"{k} {v:9.3f}" for k, v in summary[key].items())
        print(f"{key:16s} {cells}")
    for dim in (2, 3):
        if f"{dim}D_forces_ms" in summary:
            n = summary[f"{dim}D_n"][next(iter(builds))]
            rates = "  ".join(
                f"{k} {n / (v[f'{dim}D_forces_ms'] * 1e-3):.3e}"
                for k, v in ((k, {q: summary[q][k] for q in summary}) for k in builds)
            )
            print(f"{dim}D plain force pass, particle-steps/s: {rates}")
    out = {
        "benchmark": "bench_force_modes",
        "builds": {k: str(v) for k, v in builds.items()},
        "threads": 2,
        "rounds": args.rounds,
        "summary": summary,
        "raw": raw,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Verlet skin scan: sustained particle-steps per second against the skin.

Usage::

    python benchmarks/bench_skin.py --dim 3 --dt 1e-4 --skins 0.075,0.1,0.15
    python benchmarks/bench_skin.py --dim 2 --dt 8e-4 --skins 0.1,0.2,0.3

The paper fluid on a lattice (2D N = 10 000, 3D N = 29 791), one fresh child
process per skin (in h) and round, the skins in turn, each a long batch of
steps with every neighbour-list rebuild in it after a 30-step warm-up; the
best of ``--rounds`` per skin is printed with the rebuilds per step and
written with every sample to ``benchmarks/results/bench_skin_<dim>d_<dt>.json``.
``--skins 0`` is the default rule (``neighbors.verlet.default_skin``).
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
dim, edge, skin_h, steps, dt = {dim}, {edge}, {skin_h}, {steps}, {dt}
sim = make(dim, edge, dt, None if skin_h == 0 else skin_h * 0.8)
n = sim.state.n
sim.run(30)
b0 = sim.nlist.n_builds
t0 = time.perf_counter()
sim.run(steps)
el = time.perf_counter() - t0
print(json.dumps({{"skin_over_h": sim.skin / 0.8,
                  "particle_steps_per_s": n * steps / el,
                  "builds": sim.nlist.n_builds - b0, "steps": steps, "n": n}}))
"""
)


def main() -> None:
    """Run the scan and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, default=3, choices=[2, 3])
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--skins", default="0.075,0.1,0.15,0.2", help="skins in h")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    edge, steps = (20.0, 400) if args.dim == 2 else (6.2, 100)
    skins = [float(x) for x in args.skins.split(",")]
    env = dict(os.environ, NUMBA_NUM_THREADS=str(args.threads))
    samples: dict[str, list[dict]] = {str(s): [] for s in skins}
    for _ in range(args.rounds):
        for s in skins:
            code = CHILD.format(
                dim=args.dim, edge=edge, skin_h=s, steps=steps, dt=args.dt
            )
            out = subprocess.run(
                [sys.executable, "-c", code], env=env, check=True, capture_output=True,
                text=True,
            )  # fmt: skip
            samples[str(s)].append(json.loads(out.stdout.strip().splitlines()[-1]))
    for s in skins:
        best = max(samples[str(s)], key=lambda d: d["particle_steps_per_s"])
        print(
            f"{args.dim}D dt={args.dt:g} skin {best['skin_over_h']:.3f} h: "
            f"{best['particle_steps_per_s']:.3e} particle-steps/s, "
            f"{best['builds'] / best['steps']:.2f} rebuilds a step"
        )
    out_path = HERE / "results" / f"bench_skin_{args.dim}d_{args.dt:g}.json"
    out_path.write_text(json.dumps({"args": vars(args), "samples": samples}, indent=1))
    print(f"wrote {out_path}")


if __name__ == "__main__":
    main()

"""Cost of the coupling layer: per-call overhead and the pool's parallel efficiency.

Usage::

    python benchmarks/bench_coupling.py --rounds 5

The Quickstart cell of the paper fluid (2D, rho0 = 1, dx = 0.2, eta = 3,
c = 80, kT = 1; core 4.8, shell 1.6, buffer 1.6; N = 3136; automatic dt at a
reference shear rate 4; one thread), timed interleaved in one run:

* **per-call overhead**: for calls of ``n`` steps (100, 1000, 5000), the wall
  time of ``MicroCell.advance`` (setting the schedule, the two runs around
  the discard, the window statistics and the velocity-map fit) against the
  same cell's own ``Simulation.run(n)`` with the same operations; each round
  times both once, the minimum over rounds is kept;
* **pool per-call overhead**: a ``CellPool`` of one worker: the wall time of
  its calls against the cells' own time inside them (the Dask round trip,
  the checkpoint and the response file of each call), and the cells' time
  in the worker against the same calls in this process;
* **parallel efficiency**: 4 cells x 3 calls of 1000 steps on pools of 1 and
  2 workers, ``E = T_1 / (2 T_2)``.

Prints particle-steps per second and writes
``benchmarks/results/bench_coupling.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SHEAR = np.array([[0.0, 2.0], [0.0, 0.0]])


def make_cell(seed: int = 1):
    from vrheo.coupling import MicroCell

    return MicroCell.from_parts(
        fluid={"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0, "h_over_dx": 4.0},
        geometry={"dim": 2, "l": [4.8], "l_bc": 1.6, "l_0": 1.6, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": 4.0, "N_u": 10},
        run={"seed": seed, "threads": 1},
        measurement={"sample_every": 5, "bins": 1},
    )


def call_overhead(rounds: int, sizes: tuple[int, ...]) -> dict:
    """advance(L, n dt) against sim.run(n) on one cell, interleaved."""
    cell = make_cell()
    cell.advance(SHEAR, 20 * cell.dt)  # kernels loaded, list built
    best = {n: [np.inf, np.inf] for n in sizes}
    for _ in range(rounds):
        for n in sizes:
            t0 = time.perf_counter()
            cell.exp.sim.run(n)
            cell.target_step += n  # keep the cell's clock in step
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cell.advance(SHEAR, n * cell.dt, discard=0.1 * n * cell.dt)
            t2 = time.perf_counter()
            best[n][0] = min(best[n][0], t1 - t0)
            best[n][1] = min(best[n][1], t2 - t1)
    N = cell.exp.sim.state.n
    out = {}
    for n, (run_s, call_s) in best.items():
        out[str(n)] = {
            "steps": n,
            "run_s": run_s,
            "advance_s": call_s,
            "overhead": call_s / run_s - 1.0,
            "particle_steps_per_s": N * n / call_s,
        }
        print(f"call of {n:5d} steps: advance {call_s:.3f} s, run {run_s:.3f} s, "
              f"overhead {100 * (call_s / run_s - 1):+.1f} %")  # fmt: skip
    return out


def pool_time(
    n_workers: int, n_cells: int, calls: int, steps: int
) -> tuple[float, float]:
    """Wall time of ``calls`` rounds of ``advance_all`` on a fresh pool, and
    the cells' own time inside it (the sum of the responses' ``wall_s``)."""
    from vrheo.coupling import CellPool

    base = make_cell()
    base.advance(0 * SHEAR, 20 * base.dt)
    with tempfile.TemporaryDirectory() as d, CellPool(d, n_workers=n_workers) as pool:
        pool.add_warm([f"c{i}" for i in range(n_cells)], base, seed=10)
        pool.advance_all([SHEAR] * n_cells, 10 * base.dt)  # workers warm
        t0 = time.perf_counter()
        inside = 0.0
        for _ in range(calls):
            rs = pool.advance_all([SHEAR] * n_cells, steps * base.dt)
            inside += sum(r.wall_s for r in rs)
        return time.perf_counter() - t0, inside


def inprocess_time(n_cells: int, calls: int, steps: int) -> float:
    base = make_cell()
    base.advance(0 * SHEAR, 20 * base.dt)
    cells = [base.warm_copy(10 + i) for i in range(n_cells)]
    for c in cells:
        c.advance(SHEAR, 10 * base.dt)
    t0 = time.perf_counter()
    for _ in range(calls):
        for c in cells:
            c.advance(SHEAR, steps * base.dt)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    out: dict = {
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d"),
        "rounds": args.rounds,
        "calls": call_overhead(args.rounds, (100, 1000, 5000)),
    }
    t_in = inprocess_time(2, 3, 1000)
    t_p1, inside = pool_time(1, 2, 3, 1000)
    out["pool_call_overhead"] = {
        "inprocess_s": t_in,
        "pool_1_worker_s": t_p1,
        "cells_inside_pool_s": inside,
        # Dask round trip, checkpoint and response files per call
        "layer_overhead": t_p1 / inside - 1.0,
        # the same calls in the worker process against this process
        "worker_against_inprocess": inside / t_in - 1.0,
    }
    print(f"pool layer (Dask, checkpoint, response) per call of 1000 steps: "
          f"{100 * (t_p1 / inside - 1):+.2f} %; the cells in the worker against "
          f"in-process: {100 * (inside / t_in - 1):+.1f} %")  # fmt: skip
    t1, _ = pool_time(1, 4, 3, 1000)
    t2, _ = pool_time(2, 4, 3, 1000)
    eff = t1 / (2 * t2)
    out["parallel"] = {"cells": 4, "calls": 3, "steps": 1000, "one_worker_s": t1,
                       "two_workers_s": t2, "efficiency": eff}  # fmt: skip
    print(f"pool of 2 workers: {t1:.1f} s -> {t2:.1f} s, efficiency {eff:.2f}")
    path = HERE / "results" / "bench_coupling.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {path}")


if __name__ == "__main__":
    main()

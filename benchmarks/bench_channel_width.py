"""How the cost of the melt channel start-up scales with the channel width:
HMM against the direct particle simulation (docs/coupling.md, "The melt").

Usage::

    python benchmarks/bench_channel_width.py [--widths 10 20 40] [--time 0.5]

The set-up of ``examples/hmm_melt_channel.py`` (FENE tetramer melt, dt =
5e-4, one thread). Measured here, for each half-width H:

* the direct simulation: CPU seconds per unit simulated time of the reverse
  Poiseuille box ``4.8 x 2H`` (2400 particles at H = 10), over ``--time``
  time units after a short warm-up;
* HMM: the CPU seconds per unit simulated time of one melt cell (the
  Quickstart cell, 3136 particles, calls of one macro step, 0.1), the same
  for every H: a call's duration is the macro step, and the cell does not
  depend on H.

The start-up lasts ``t_end = 20 (H / 10)^2`` (the recorded run's 20 at H =
10; the slowest mode decays as H^2 / nu). Predicted cost of the whole
start-up: direct ``replicas x c_direct(H) x t_end``, HMM ``faces x c_cell x
t_end`` (8 faces and 4 replicas, as recorded); their ratio grows as
``c_direct(H)``, i.e. with the particle count, linearly in H. Prints
particle-steps per second, the costs and the width where HMM becomes the
cheaper route; writes ``benchmarks/results/bench_channel_width.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FACES, REPLICAS, T_END_10 = 8, 4, 20.0


def melt_example():
    """``examples/hmm_melt_channel.py`` as a module: the melt, dt, g and the
    HMM cell are the example's, not copies."""
    import importlib.util

    path = HERE.parent / "examples" / "hmm_melt_channel.py"
    spec = importlib.util.spec_from_file_location("hmm_melt_channel", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


EX = melt_example()


def direct_cost(H: float, t: float) -> dict:
    """CPU seconds per unit time of the direct box of half-width ``H``."""
    from vrheo.coupling.study import run_channel_direct

    sections = {"fluid": EX.FLUID, "geometry": {"dim": 2, "dx": 0.2},
                "run": {"seed": 100, "threads": 1, "dt": EX.DT}}  # fmt: skip
    run_channel_direct(sections, H, EX.G, 0.05, record_every=0.05)  # warm-up
    d = run_channel_direct(sections, H, EX.G, t, record_every=t / 4)
    sim_time = d["steps"] * d["dt"]
    return {
        "H": H,
        "particles": d["particles"],
        "cpu_s_per_time": d["cpu_seconds"] / sim_time,
        "particle_steps_per_s": d["particles"] * d["steps"] / d["cpu_seconds"],
    }


def cell_cost(t: float) -> dict:
    """CPU seconds per unit time of one melt cell in calls of 0.1."""
    cell = EX.make_cell(seed=1)  # the example's HMM cell (3136 particles)
    L = np.array([[0.0, 3.0], [0.0, 0.0]])
    n_calls = max(1, round(t / 0.1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cell.advance(L, 0.1)  # warm-up
        step0 = cell.step
        t0 = time.perf_counter()
        for _ in range(n_calls):
            cell.advance(L, 0.1)
        wall = time.perf_counter() - t0
    n = cell.exp.sim.state.n
    steps = cell.step - step0
    return {
        "particles": n,
        "cpu_s_per_time": wall / (n_calls * 0.1),
        "particle_steps_per_s": n * steps / wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--widths", type=float, nargs="+", default=[10.0, 20.0, 40.0])
    ap.add_argument("--time", type=float, default=0.5, help="simulated time timed")
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    cell = cell_cost(args.time)
    print(f"cell: {cell['particle_steps_per_s']:.3g} particle-steps/s, "
          f"{cell['cpu_s_per_time']:.1f} CPU-s per unit time")  # fmt: skip
    rows = []
    for H in args.widths:
        d = direct_cost(H, args.time)
        t_end = T_END_10 * (H / 10.0) ** 2
        d["t_end"] = t_end
        d["direct_cpu_s"] = REPLICAS * d["cpu_s_per_time"] * t_end
        d["hmm_cpu_s"] = FACES * cell["cpu_s_per_time"] * t_end
        d["direct_over_hmm"] = d["direct_cpu_s"] / d["hmm_cpu_s"]
        rows.append(d)
        print(f"H = {H:g}: direct {d['particles']} particles, "
              f"{d['particle_steps_per_s']:.3g} particle-steps/s; start-up "
              f"(t = {t_end:g}): direct {d['direct_cpu_s']:.0f} CPU-s "
              f"({REPLICAS} replicas), HMM {d['hmm_cpu_s']:.0f} CPU-s "
              f"({FACES} faces): ratio {d['direct_over_hmm']:.3f}")  # fmt: skip
    Hs = np.array([r["H"] for r in rows])
    ratio = np.array([r["direct_over_hmm"] for r in rows])
    slope = (
        float(np.polyfit(np.log(Hs), np.log(ratio), 1)[0]) if len(rows) > 1 else None
    )
    coef = float(np.mean(ratio / Hs))
    power = "" if slope is None else f"ratio ~ H^{slope:.2f}; "
    print(f"{power}HMM cheaper above H ~ {1.0 / coef:.0f}")
    out = {
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d"),
        "timed_time": args.time,
        "faces": FACES,
        "replicas": REPLICAS,
        "cell": cell,
        "widths": rows,
        "ratio_exponent": slope,
        "break_even_H": 1.0 / coef,
    }
    path = HERE / "results" / "bench_channel_width.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

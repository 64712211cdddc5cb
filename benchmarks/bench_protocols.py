"""Cost of the time-dependent protocols and of the Green-Kubo correlator.

Usage::

    python benchmarks/bench_protocols.py --threads 2 --rounds 5

Pairs of experiments that differ only by the feature, timed interleaved in
one run (each round times every case once, a fresh warm-up batch first), on
the paper fluid in 2D (rho0 = 1, dx = 0.2, h = 0.8, eta = 3, c = 80, kT = 1,
dt = 2e-4, sampling every 10 steps):

* ``boundary_steady`` against ``boundary_oscillatory`` (the clocked target in
  the shell imposition and the stress sampler) and
  ``boundary_oscillatory_homogeneous`` (plus the drive of every step):
  a 21.6 x 21.6 box of a 16 x 16 core, N = 11 664;
* ``equilibrium`` against ``equilibrium_green_kubo`` (the whole-box stress of
  every step into the multiple-tau correlators), a periodic 20 x 20 box,
  N = 10 000.

Prints particle-steps per second (the minimum wall time over rounds) and the
overhead of each feature, and writes ``benchmarks/results/bench_protocols.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
FLUID = {"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0}
BC = {"dim": 2, "l": [16.0], "l_bc": 1.6, "l_0": 1.2, "dx": 0.2}
BOX = {"dim": 2, "l": [20.0], "dx": 0.2}
SHEAR = {"preset": "simple_shear", "gamma_dot": 1.0, "N_u": 10}
OSC = {"kind": "oscillatory", "omega": 20.0}
CASES = {
    "boundary_steady": {"geometry": BC, "flow": SHEAR},
    "boundary_oscillatory": {"geometry": BC, "flow": SHEAR, "protocol": OSC},
    "boundary_oscillatory_homogeneous": {
        "geometry": BC,
        "flow": SHEAR,
        "protocol": {**OSC, "drive": "homogeneous"},
    },
    "equilibrium": {"geometry": BOX},
    "equilibrium_green_kubo": {
        "geometry": BOX,
        "measurement": {"green_kubo": True, "green_kubo_max_lag": 0.05},
    },
}
PAIRS = {
    "oscillatory target": ("boundary_oscillatory", "boundary_steady"),
    "homogeneous drive": ("boundary_oscillatory_homogeneous", "boundary_steady"),
    "Green-Kubo correlator": ("equilibrium_green_kubo", "equilibrium"),
}


def build(name: str, threads: int, steps: int):
    from vrheo.experiment import Experiment

    d = {"fluid": FLUID, **CASES[name]}
    meas = {"equilibration": 10, "sample_every": 10, "bins": 20}
    d["measurement"] = {**meas, **d.get("measurement", {})}
    d["run"] = {"steps": 10 * steps, "dt": 2e-4, "threads": threads, "seed": 1}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exp = Experiment.from_parts(**d)
    exp.run_to(20)  # kernels loaded, first list built
    return exp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument(
        "--only",
        default="",
        help="time only the pairs whose label contains this (e.g. Green-Kubo)",
    )
    ap.add_argument("--out", default=str(HERE / "results" / "bench_protocols.json"))
    args = ap.parse_args()
    pairs = {k: v for k, v in PAIRS.items() if args.only in k}
    cases = sorted({c for pair in pairs.values() for c in pair}, key=list(CASES).index)
    exps = {k: build(k, args.threads, args.steps) for k in cases}
    best = {k: float("inf") for k in cases}
    raw: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.rounds):
        for k, exp in exps.items():
            t0 = time.perf_counter()
            exp.run_to(exp.step + args.steps)
            dt = (time.perf_counter() - t0) / args.steps
            raw[k].append(dt)
            best[k] = min(best[k], dt)
    out = {
        "threads": args.threads,
        "rounds": args.rounds,
        "steps_per_batch": args.steps,
        "machine": platform.platform(),
        "date": time.strftime("%Y-%m-%d"),
        "cases": {},
        "overheads": {},
    }
    for k, exp in exps.items():
        n = exp.sim.state.n
        rate = n / best[k]
        out["cases"][k] = {"n": n, "particle_steps_per_s": rate, "s_per_step": raw[k]}
        print(f"{k:34s} N = {n:6d}  {rate:.3e} particle-steps/s")
    for label, (a, b) in pairs.items():
        over = best[a] / best[b] - 1.0
        out["overheads"][label] = over
        print(f"{label:34s} adds {100 * over:+.1f} % to a step")
    path = Path(args.out)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {path}")


if __name__ == "__main__":
    main()

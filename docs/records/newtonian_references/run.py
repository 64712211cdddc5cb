"""Replicas that resolve the Newtonian start-up and creep targets at 3 %.

    python docs/records/newtonian_references/run.py --part le --seeds 1-8
    python docs/records/newtonian_references/run.py --part startup --seeds 1-16
    python docs/records/newtonian_references/run.py --part creep --seeds 1-16
    python docs/records/newtonian_references/summary.py

The paper fluid (rho0 = 1, c = 80, eta = 3, kT = 1, dx = 0.2), automatic dt,
one Numba thread each (``NUMBA_NUM_THREADS=1``):

- ``le``: Lees-Edwards simple shear of an 8 x 8 box at gamma_dot = 1 (the
  homogeneous k = 0 reference of docs/validation.md), 31 000 steps, the
  first 1000 discarded, stress sampled every 2 steps: eta_s/eta_in.
- ``startup``: boundary-driven start-up from rest (core 4.8, shell 1.6,
  buffer 0.8, N_u = 10, gamma_dot = 1; the slow test's set-up), 24 000
  steps; the plateau is measured after step 1000 (t = 0.77):
  eta_s/eta_in = sigma_xy / (eta_in gamma_dot), and the core's measured rate.
- ``creep``: the same box under sigma_0 = 3.123 held by the controller
  (response time 0.2, first guess gamma_dot = 1.5), 24 000 steps, the rate
  averaged after step 1300 (5 controller times).

Each replica writes ``<part>_seed<S>.json`` beside this script: the
result's value and time-series error (and the seed, steps and dt).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

from vrheo.experiment.core import Experiment
from vrheo.io.config import validate_experiment

HERE = Path(__file__).resolve().parent
FLUID = {"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0}
BC_GEOMETRY = {"dim": 2, "l": 4.8, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2}
STEPS = {"le": 31_000, "startup": 24_000, "creep": 24_000}


def sections(part: str, seed: int) -> dict:
    """The experiment of one replica."""
    steps = STEPS[part]
    run = {"seed": seed, "steps": steps}
    if part == "le":
        return {
            "geometry": {"dim": 2, "l": 8.0, "dx": 0.2},
            "flow": {
                "preset": "simple_shear",
                "method": "lees_edwards",
                "gamma_dot": 1.0,
            },
            "run": run,
            "measurement": {"equilibration": 1000, "sample_every": 2},
        }
    flow = {"preset": "simple_shear", "gamma_dot": 1.0, "N_u": 10}
    if part == "startup":
        return {
            "geometry": BC_GEOMETRY,
            "flow": flow,
            "protocol": {"kind": "startup"},
            "run": run,
            "measurement": {"equilibration": 1000, "sample_every": 5, "bins": 1},
        }
    return {
        "geometry": BC_GEOMETRY,
        "flow": {**flow, "gamma_dot": 1.5},
        "protocol": {"kind": "creep", "stress": 3.123, "response_time": 0.2},
        "run": run,
        "measurement": {"equilibration": 1300, "sample_every": 5},
    }


#: the results each part keeps
KEEP = {
    "le": ("eta_s_over_eta",),
    "startup": ("eta_s_over_eta", "L_xy_measured"),
    "creep": ("creep_rate", "creep_stress"),
}


def one(part: str, seed: int) -> dict:
    """Run one replica and return its record."""
    t0 = time.perf_counter()
    exp = Experiment(validate_experiment({"fluid": FLUID, **sections(part, seed)}))
    exp.run_to()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = exp.results(include_performance=False)
    out = {
        "part": part,
        "seed": seed,
        "steps": STEPS[part],
        "dt": exp.derived.dt,
        "n_particles": exp.sim.state.n,
        "wall_s": time.perf_counter() - t0,
    }
    for key in KEEP[part]:
        out[key] = [res[key]["value"], res[key]["error"]]
    return out


def seed_range(text: str) -> list[int]:
    """``"1-8"`` or ``"3"``."""
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=sorted(STEPS), required=True)
    ap.add_argument("--seeds", default="1-8")
    args = ap.parse_args()
    for seed in seed_range(args.seeds):
        rec = one(args.part, seed)
        path = HERE / f"{args.part}_seed{seed}.json"
        path.write_text(json.dumps(rec, indent=1) + "\n")
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()

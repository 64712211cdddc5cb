"""FENE tetramer melt (N = 4, lambda_max = 2.4) at equilibrium: the causal,
plain and dropped Green-Kubo estimates of one trajectory, block mean and
error of the running integral at t = 0.05, 0.5, 2, 4 and 6.

    python melt_probe.py L BLOCKS BLOCK_TIME SEED

``melt_probe_l4.0_seed3.json``: ``python melt_probe.py 4.0 12 10 3`` (4 x 4
box, 400 beads, 12 blocks of 10 time units after a rest of 10; 2026-12-25,
engine of commit 76d2b21, 13 min on one core).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from vrheo.experiment import Experiment
from vrheo.measure.green_kubo import viscosity_integral

DT, REST = 5e-4, 20000
FLUID = {"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0,
         "chains": {"N": 4, "phi_p": 1.0, "lambda_max": 2.4}}  # fmt: skip


def main(length: float, blocks: int, block_time: float, seed: int) -> None:
    steps = int(blocks * block_time / DT)
    exp = Experiment.from_parts(
        fluid=FLUID,
        geometry={"dim": 2, "l": length, "dx": 0.2},
        run={"steps": REST + steps, "dt": DT, "seed": seed, "threads": 1},
        measurement={
            "equilibration": REST,
            "sample_every": 1000,
            "green_kubo": True,
            "green_kubo_blocks": blocks,
            "green_kubo_max_lag": 8.0,
        },
        output={"report": False},
    )
    t0 = time.time()
    exp.run_to()
    print("wall", time.time() - t0, flush=True)
    gk = exp.green_kubo
    out = {}
    for est in ("causal", "plain", "dropped"):
        t, G = gk.modulus_blocks(1.0, DT, estimator=est)
        run = viscosity_integral(t, G)
        for tc in (0.05, 0.5, 2.0, 4.0, 6.0):
            e = run[:, int(np.searchsorted(t, tc))]
            out[f"{est}@{tc}"] = (
                float(e.mean()),
                float(e.std(ddof=1) / np.sqrt(len(e))),
            )
    for k, v in out.items():
        print(k, f"{v[0]:.3f} +- {v[1]:.3f}")
    Path(f"melt_probe_l{length}_seed{seed}.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    a = sys.argv[1:]
    main(float(a[0]), int(a[1]), float(a[2]), int(a[3]))

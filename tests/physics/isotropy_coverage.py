"""Coverage of the at-rest stress error bars over independent seeds.

    python -m tests.physics.isotropy_coverage --first 10 --seeds 40

Runs the former single-run form of ``test_zero_flow_equilibrium_stress_is_isotropic``
(``equilibrium_stress(edge=4.0, steps=6000)``: a 4 x 4 box of the paper
fluid at rest, 1000 steps of warm-up, the whole-box stress every 2 steps)
with ``VRHEO_VALIDATION_SEED`` = first .. first + seeds - 1, and reports for
sigma_xx - sigma_yy, sigma_xy and the kinetic sigma_xy the fraction of
``|mean / sem|`` within 1 and 2, the largest ``|z|``, and the seed-to-seed
scatter of the means over the mean error bar (1 when the error bars are
right), for each estimator of ``mean_with_error``. Writes
``docs/records/isotropy_coverage.json``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from vrheo.measure.statistics import mean_with_error

from . import test_rheometry as rheometry

METHODS = ("conservative", "pymbar", "blocks")
RECORDS = Path(__file__).resolve().parents[2] / "docs" / "records"
OUT = RECORDS / "isotropy_coverage.json"


def one_seed(k: int) -> dict:
    os.environ["VRHEO_VALIDATION_SEED"] = str(k)
    _, samp, _, n = rheometry.equilibrium_stress(edge=4.0, steps=6000)
    every = rheometry.at_rest_series(samp, n)
    series = {k: every[k] for k in ("sxx-syy", "sxy", "kxy")}
    rec: dict = {"k": k}
    for name, a in series.items():
        for meth in METHODS:
            m = mean_with_error(a, method=meth)
            rec[f"{name}/{meth}"] = [m.mean, m.sem]
    return rec


def summarise(recs: list[dict]) -> dict:
    out = {}
    for key in recs[0]:
        if key == "k":
            continue
        m = np.array([r[key][0] for r in recs])
        e = np.array([r[key][1] for r in recs])
        z = np.abs(m / e)
        out[key] = {
            "within_1": float(np.mean(z <= 1)),
            "within_2": float(np.mean(z <= 2)),
            "max_abs_z": float(z.max()),
            "scatter_over_mean_sem": float(m.std(ddof=1) / e.mean()),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--first", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    recs = []
    for k in range(args.first, args.first + args.seeds):
        recs.append(one_seed(k))
        print(json.dumps(recs[-1]), flush=True)
    doc = {"seeds": [r["k"] for r in recs], "summary": summarise(recs), "runs": recs}
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    for key, s in doc["summary"].items():
        print(key, s)


if __name__ == "__main__":
    main()

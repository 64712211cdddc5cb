"""The melt's creep rate at sigma_0 = 13.03 against the rate its steady flow
curve gives, over seeds: each seed one creep run and one steady run at
gamma_dot = 1 (160 000 steps each, the commands of docs/validation.md,
"Melts: Green-Kubo, SAOS and creep", with ``--seed S --out seedS``); seed 1
is the recorded run of docs/records/melt_viscoelasticity.json.

    python docs/records/melt_creep_seeds/summary.py

Pools each run's own error (the time-series error of its settled rate or
of its steady stress) and prints the replica scatter beside it; the
reference rate is ``flow_curve_rate`` of examples/melt_linear_viscoelasticity.py
(the local power law through the mean steady point, slope n = 0.90).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(ROOT / "examples"))

from melt_linear_viscoelasticity import flow_curve_rate  # noqa: E402


def pooled(values: list[list[float]]) -> tuple[float, float, float]:
    """Mean, pooled error (the runs' own errors) and the replica scatter's."""
    n = len(values)
    mean = sum(v[0] for v in values) / n
    err = math.sqrt(sum(v[1] ** 2 for v in values)) / n
    scatter = math.sqrt(sum((v[0] - mean) ** 2 for v in values) / (n - 1) / n)
    return mean, err, scatter


def main() -> dict:
    rec = json.loads((ROOT / "docs/records/melt_viscoelasticity.json").read_text())
    creep = [rec["creep"][0]["creep_rate"]]
    steady = [rec["steady"]["eta"]]
    seeds = [1]
    for d in sorted(HERE.glob("seed*")):
        c = json.loads((d / "creep_stress13.03.json").read_text())
        creep.append(c["creep_rate"])
        steady.append(json.loads((d / "steady_rate1.json").read_text())["eta"])
        seeds.append(int(d.name[4:]))
    c, ce, cs = pooled(creep)
    e, ee, es = pooled(steady)
    ref = flow_curve_rate(13.03, {"gamma_dot": 1.0, "eta": [e, ee]})
    ratio = c / ref[0]
    rerr = ratio * math.hypot(ce / c, ref[1] / ref[0])
    out = {
        "seeds": seeds,
        "creep_rates": creep,
        "steady_eta": steady,
        "creep_rate": [c, ce, cs],
        "eta_rate_1": [e, ee, es],
        "flow_curve_rate": ref[:2],
        "ratio": [ratio, rerr],
        "z": (ratio - 1.0) / rerr,
        "three_errors": 3 * rerr,
    }
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    (HERE / "summary.json").write_text(json.dumps(main(), indent=1) + "\n")

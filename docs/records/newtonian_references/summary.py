"""The Newtonian start-up plateau and creep rate against their references.

    python docs/records/newtonian_references/summary.py

Reads the replicas written by ``run.py`` beside this script and writes
``summary.json``:

- ``le``: the fluid's Lees-Edwards viscosity eta_s/eta_in (8 x 8,
  gamma_dot = 1) over seeds;
- ``startup_plateau``: the boundary-driven start-up's plateau
  eta_s/eta_in over replicas, and its ratio to the Lees-Edwards value;
- ``creep``: the settled rate under sigma_0 = 3.123 over replicas, against
  the rate the steady flow curve of the same box gives for sigma_0 (the
  plateaus above: the fluid is Newtonian, so the curve is flat,
  sigma_0 / eta_s(gamma_dot = 1)), and against sigma_0 / eta_LE.

Each mean carries the larger of two errors: the runs' own time-series errors
pooled, and the replica scatter (both are printed). A ratio's error combines
the two relative errors; ``three_errors`` is 3 of them, the resolution of
the 3 % targets.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
ETA_IN = 3.0
SIGMA_0 = 3.123


def replicas(part: str, key: str) -> list[list[float]]:
    """[value, error] of ``key`` in every replica of ``part``."""
    files = sorted(HERE.glob(f"{part}_seed*.json"))
    return [json.loads(f.read_text())[key] for f in files]


def pooled(values: list[list[float]]) -> dict:
    """Mean; the pooled own error; the replica scatter's error; the larger."""
    n = len(values)
    mean = sum(v[0] for v in values) / n
    own = math.sqrt(sum(v[1] ** 2 for v in values)) / n
    scatter = math.sqrt(sum((v[0] - mean) ** 2 for v in values) / (n - 1) / n)
    return {
        "n": n,
        "mean": mean,
        "error_own": own,
        "error_scatter": scatter,
        "error": max(own, scatter),
    }


def ratio(a: float, ea: float, b: float, eb: float) -> dict:
    """a / b with its error, its z against 1 and three errors."""
    r = a / b
    e = r * math.hypot(ea / a, eb / b)
    return {"ratio": r, "error": e, "z": (r - 1.0) / e, "three_errors": 3.0 * e}


def main() -> dict:
    le = pooled(replicas("le", "eta_s_over_eta"))
    plateau = pooled(replicas("startup", "eta_s_over_eta"))
    rate = pooled(replicas("creep", "creep_rate"))
    curve = SIGMA_0 / (ETA_IN * plateau["mean"])
    curve_err = curve * plateau["error"] / plateau["mean"]
    le_rate = SIGMA_0 / (ETA_IN * le["mean"])
    le_rate_err = le_rate * le["error"] / le["mean"]
    return {
        "le": le,
        "startup_plateau": plateau,
        "startup_plateau_over_le": ratio(
            plateau["mean"], plateau["error"], le["mean"], le["error"]
        ),
        "creep": rate,
        "flow_curve_rate": [curve, curve_err],
        "creep_over_flow_curve": ratio(rate["mean"], rate["error"], curve, curve_err),
        "le_rate": [le_rate, le_rate_err],
        "creep_over_le_rate": ratio(rate["mean"], rate["error"], le_rate, le_rate_err),
    }


if __name__ == "__main__":
    out = main()
    print(json.dumps(out, indent=1))
    (HERE / "summary.json").write_text(json.dumps(out, indent=1) + "\n")

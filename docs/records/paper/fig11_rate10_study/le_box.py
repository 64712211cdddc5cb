"""The Lees-Edwards box study of docs/records/paper/fig11_rate10_study.json
(key ``c160_le_box_N4``).

Usage: ``python le_box.py "LE 12x12"`` in a folder holding one ``vrheo run``
folder per file of this directory (``run_<file stem>``, e.g.
``run_le8_n4_c160_s1``). Prints each case against the named reference: the
mean of its seeds, its error the larger of sqrt(sum e_i^2)/n and the seeds'
standard error. The 4 x 4 reference and the BC runs come from the JSON
(``c160_6h_cell_N4``). Writes ``summary.json``.
"""

import json
import math
import sys
from pathlib import Path

K = ("eta_s", "eta_bonded", "N1", "chain_theta_deg", "chain_R2")
RECORD = Path(__file__).resolve().parent.parent / "fig11_rate10_study.json"


def mean(rows: list) -> dict:
    """Seed mean of each quantity with the larger of the two errors."""
    out = {}
    for k in K:
        v = [r[k][0] for r in rows]
        e = [r[k][1] for r in rows]
        m = sum(v) / len(v)
        own = math.sqrt(sum(x * x for x in e)) / len(e)
        scatter = 0.0
        if len(v) > 1:
            var = sum((x - m) ** 2 for x in v) / (len(v) - 1)
            scatter = math.sqrt(var / len(v))
        out[k] = (m, max(own, scatter))
    return out


def runs(pattern: str) -> list:
    """The results of ``run_<pattern>_s1..3`` that exist."""
    rows = []
    for s in (1, 2, 3):
        f = Path(f"run_{pattern}_s{s}") / "results.json"
        if f.exists():
            r = json.loads(f.read_text())["results"]
            rows.append({k: (r[k]["value"], r[k]["error"]) for k in K})
    return rows


def main(reference: str) -> dict:
    rec = json.loads(RECORD.read_text())["c160_6h_cell_N4"]
    cases = {
        "LE 4x4": rec["le"],
        "LE 8x8": runs("le8_n4_c160"),
        "LE 12x12": runs("le12_n4_c160"),
        "BC com": rec["bc_com"],
        "BC com margin h": runs("bc_n4_c160_margin"),
    }
    ref = mean(cases[reference])
    out = {}
    for name, rows in cases.items():
        if not rows:
            continue
        m = mean(rows)
        out[name] = {"n": len(rows), "mean": m}
        cells = []
        for k in K:
            rel = 100 * (m[k][0] / ref[k][0] - 1)
            z = (m[k][0] - ref[k][0]) / math.hypot(m[k][1], ref[k][1])
            cells.append(f"{k} {m[k][0]:.4g}+-{m[k][1]:.2g} ({rel:+.1f}%, z {z:+.1f})")
        print(f"{name} (n={len(rows)}): " + "; ".join(cells))
    Path("summary.json").write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "LE 12x12")

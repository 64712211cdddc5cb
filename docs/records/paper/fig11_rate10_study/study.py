"""The analysis of docs/records/paper/fig11_rate10_study.json.

Usage: ``python study.py RUNS`` where RUNS holds one ``vrheo run`` folder
per file of this directory (``run_<file stem>``, e.g. ``run_bc_s2``); seed 1
of the item's own set-up comes from ``docs/records/paper/fig11.json``. Each
case is the mean of its seeds with the error sqrt(sum e_i^2)/n of the runs'
own errors, compared with the Lees-Edwards mean of the same melt and rate.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[4]
K = ("eta_s", "eta_bonded", "N1", "chain_theta_deg", "chain_R2")


def load(path: Path) -> dict:
    with open(path) as f:
        return json.load(f)


def main(runs: Path) -> dict:
    rec = load(ROOT / "docs" / "records" / "paper" / "fig11.json")["data"]["points"]

    def res(name: str) -> dict:
        r = load(runs / name / "results.json")["results"]
        return {k: (r[k]["value"], r[k]["error"]) for k in K}

    def item(n: int, g: int, m: str) -> dict:
        return {k: tuple(rec[f"N{n}_g{g}_{k}"][m]) for k in K}

    def seeds(pattern: str, which=(1, 2, 3)) -> list:
        return [res(pattern.format(s)) for s in which]

    cases = {
        "N2_g10_le": [item(2, 10, "le"), res("run_le_s2"), res("run_le_s3")],
        "N2_g10_com_buffer2h": [item(2, 10, "com"), res("run_bc_s2"), res("run_bc_s3")],
        "N2_g10_com_buffer2h_margin0.4": seeds("run_bc_s{}_margin"),
        "N2_g10_com_buffer2h_Nu1": seeds("run_bc_s{}_nu1"),
        "N2_g10_com_buffer4h": seeds("run_bc_s{}_buffer4h"),
        "N2_g10_beads_buffer2h": [item(2, 10, "beads")],
        "N2_g10_beads_buffer4h": seeds("run_bc_s{}_beads_buffer4h"),
        "N4_g10_le": [item(4, 10, "le"), res("run_le_n4_s2"), res("run_le_n4_s3")],
        "N4_g10_com_buffer2h": [
            item(4, 10, "com"),
            res("run_bc_s2_n4"),
            res("run_bc_s3_n4"),
        ],
        "N4_g10_com_buffer4h": seeds("run_bc_s{}_n4_buffer4h"),
        "N4_g10_beads_buffer2h": [item(4, 10, "beads")],
        "N4_g10_beads_buffer4h": seeds("run_bc_s{}_n4_beads_buffer4h"),
        "N4_g3_le": [item(4, 3, "le")],
        "N4_g3_com_buffer2h": [item(4, 3, "com")],
        "N4_g3_com_buffer4h": [res("run_n4_rate3_com_buffer4h")],
        "N4_g3_beads_buffer2h": [item(4, 3, "beads")],
        "N4_g3_beads_buffer4h": [res("run_n4_rate3_beads_buffer4h")],
    }

    def mean(rows: list) -> dict:
        out = {}
        for k in K:
            v = np.array([r[k] for r in rows])
            out[k] = (v[:, 0].mean(), math.sqrt((v[:, 1] ** 2).sum()) / len(v))
        return out

    doc: dict = {"cases": {}}
    for name, rows in cases.items():
        m = mean(rows)
        ref = mean(cases["_".join(name.split("_")[:2]) + "_le"])
        row: dict = {"seeds": len(rows), "per_seed": rows, "mean": m, "vs_le": {}}
        for k in K:
            e = math.hypot(m[k][1], ref[k][1])
            row["vs_le"][k] = {
                "rel": m[k][0] / ref[k][0] - 1,
                "z": (m[k][0] - ref[k][0]) / e,
            }
        doc["cases"][name] = row
        cells = [
            f"{k} {m[k][0]:.4g} +- {m[k][1]:.2g} "
            f"({100 * row['vs_le'][k]['rel']:+.1f} %, z {row['vs_le'][k]['z']:+.1f})"
            for k in K
        ]
        print(f"{name} (n = {len(rows)}): " + "; ".join(cells))
    return doc


if __name__ == "__main__":
    main(Path(sys.argv[1]))

"""The buffer study of the Fig. 11 rate-10 points: every variant's seeds against Lees-Edwards."""
import json, math
from pathlib import Path
import numpy as np
HERE = Path(__file__).parent
K = ('eta_s', 'eta_bonded', 'N1', 'chain_theta_deg', 'chain_R2')
rec = json.load(open("/work/main/docs/records/paper/fig11.json"))["data"]["points"]
def res(f):
    r = json.load(open(HERE / f / "results.json"))["results"]
    return {k: (r[k]["value"], r[k]["error"]) for k in K} | {"kT": r["kT"]["value"], "rho": r["rho"]["value"]}
def rec_point(n, g, m):
    return {k: tuple(rec[f"N{n}_g{g}_{k}"][m]) for k in K}
def mean(runs):
    out = {}
    for k in K:
        v = np.array([r[k] for r in runs]); out[k] = (v[:, 0].mean(), math.sqrt((v[:, 1] ** 2).sum()) / len(v))
    return out
cases = {
 "N2_g10_le": [rec_point(2, 10, "le"), res("run_le_s2"), res("run_le_s3")],
 "N2_g10_com_buffer2h": [rec_point(2, 10, "com"), res("run_bc_s2"), res("run_bc_s3")],
 "N2_g10_com_buffer2h_margin0.4": [res(f"run_bc_s{s}_margin") for s in (1, 2, 3)],
 "N2_g10_com_buffer2h_Nu1": [res(f"run_bc_s{s}_nu1") for s in (1, 2, 3)],
 "N2_g10_com_buffer4h": [res(f"run_bc_s{s}_buffer4h") for s in (1, 2, 3)],
 "N2_g10_beads_buffer2h": [rec_point(2, 10, "beads")],
 "N2_g10_beads_buffer4h": [res(f"run_bc_s{s}_beads_buffer4h") for s in (1, 2, 3)],
 "N4_g10_le": [rec_point(4, 10, "le"), res("run_le_n4_s2"), res("run_le_n4_s3")],
 "N4_g10_com_buffer2h": [rec_point(4, 10, "com"), res("run_bc_s2_n4"), res("run_bc_s3_n4")],
 "N4_g10_com_buffer4h": [res(f"run_bc_s{s}_n4_buffer4h") for s in (1, 2, 3)],
 "N4_g10_beads_buffer2h": [rec_point(4, 10, "beads")],
 "N4_g10_beads_buffer4h": [res(f"run_bc_s{s}_n4_beads_buffer4h") for s in (1, 2, 3)],
 "N4_g3_le": [rec_point(4, 3, "le")],
 "N4_g3_com_buffer2h": [rec_point(4, 3, "com")],
 "N4_g3_com_buffer4h": [res("run_n4_rate3_com_buffer4h")],
 "N4_g3_beads_buffer2h": [rec_point(4, 3, "beads")],
 "N4_g3_beads_buffer4h": [res("run_n4_rate3_beads_buffer4h")],
}
doc = {"cases": {}}
for name, runs in cases.items():
    m = mean(runs); ref = mean(cases[name.split("_")[0] + "_" + name.split("_")[1] + "_le"])
    sc = {k: (float(np.std([r[k][0] for r in runs], ddof=1) / math.sqrt(len(runs))) if len(runs) > 1 else None) for k in K}
    row = {"seeds": len(runs), "per_seed": [{k: r[k] for k in K} for r in runs], "mean": m, "scatter_error": sc, "vs_le": {}}
    for k in K:
        d = m[k][0] - ref[k][0]; e = math.hypot(m[k][1], ref[k][1])
        row["vs_le"][k] = {"rel": m[k][0] / ref[k][0] - 1, "z": d / e}
    doc["cases"][name] = row
    print(f"{name:32s} n={len(runs)} " + "  ".join(f"{k[:8]} {m[k][0]:.4g}+-{m[k][1]:.2g} ({100*row['vs_le'][k]['rel']:+.1f}%, z {row['vs_le'][k]['z']:+.1f})" for k in K))
json.dump(doc, open(HERE / "study.json", "w"), indent=1)

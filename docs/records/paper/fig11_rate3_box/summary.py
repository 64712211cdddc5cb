"""The Lees-Edwards box check of docs/records/paper/fig11_rate3_box.json.

Usage: ``python summary.py`` in a folder holding one ``vrheo run`` folder
per file of this directory (``run_<file stem>``, e.g.
``run_le12_n4_rate3_s1``). Prints, for each case (box and rate), the mean
of its seeds, its error the larger of sqrt(sum e_i^2)/n and the seeds'
standard error, and the 4 x 4 and the gamma_dot = 10 cases against the 12 x
12 box at gamma_dot = 3. Writes ``summary.json``.
"""

import json
import math
from pathlib import Path

K = ("eta_s", "eta_bonded", "N1", "chain_theta_deg", "chain_R2")
CASES = ("le4_n4_rate3", "le12_n4_rate3", "le12_n4_rate10_c80")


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


def runs(case: str) -> list:
    """The results of ``run_<case>_s1..3`` that exist."""
    rows = []
    for s in (1, 2, 3):
        f = Path(f"run_{case}_s{s}") / "results.json"
        if f.exists():
            res = json.loads(f.read_text())["results"]
            rows.append({k: (res[k]["value"], res[k]["error"] or 0.0) for k in K})
    return rows


def main() -> None:
    """Print each case and its difference from the 12 x 12 box at rate 3."""
    summary = {c: {"seeds": len(runs(c)), **mean(runs(c))} for c in CASES if runs(c)}
    ref = summary["le12_n4_rate3"]
    for case, row in summary.items():
        print(f"{case} ({row['seeds']} seeds)")
        for k in K:
            v, e = row[k]
            r, re = ref[k]
            z = (v - r) / math.hypot(e, re) if case != "le12_n4_rate3" else 0.0
            rel = 100 * (v / r - 1)
            print(f"  {k:16s} {v:9.4f} +- {e:.4f}  {rel:+6.1f} % z {z:+.1f}")
    Path("summary.json").write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

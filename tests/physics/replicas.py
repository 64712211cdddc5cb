"""Run the CI validation tier on independent seeds and report its pass rate.

    python -m tests.physics.replicas --replicas 5 --out validation-replicas

Replica k runs ``pytest -m "validation and not slow" tests/physics`` with
``VRHEO_VALIDATION_SEED=k`` (every validation run's seed shifted by 1000 k,
``tests/physics/checks.py``) and ``VRHEO_VALIDATION_LOG`` pointing at
``<out>/checks-k.jsonl``; the per-test outcomes go to ``<out>/junit-k.xml``.
The summary (``<out>/summary.json`` and stdout) gives, per test, the number of
replicas that passed, and, over every 3-sigma check, the distribution of
``|z|`` (fraction within 1, 2, 3). ``--first`` sets the first replica index
(0 is the recorded CI seed set); ``--jobs 2`` runs two replicas at once with
one Numba thread each.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def run_replica(k: int, out: Path, threads: int) -> subprocess.Popen:
    env = dict(os.environ)
    env["VRHEO_VALIDATION_SEED"] = str(k)
    env["VRHEO_VALIDATION_LOG"] = str(out / f"checks-{k}.jsonl")
    env["NUMBA_NUM_THREADS"] = str(threads)
    cmd = [
        sys.executable, "-m", "pytest", "-m", "validation and not slow",
        "tests/physics", "-q", "-p", "no:cacheprovider",
        f"--junitxml={out / f'junit-{k}.xml'}",
    ]  # fmt: skip
    log = open(out / f"pytest-{k}.log", "w", encoding="utf-8")  # noqa: SIM115
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)


def outcomes(junit: Path) -> dict[str, bool]:
    """test id -> passed, from a JUnit XML report."""
    res: dict[str, bool] = {}
    for case in ET.parse(junit).getroot().iter("testcase"):
        name = f"{case.get('classname')}::{case.get('name')}"
        failed = any(c.tag in ("failure", "error") for c in case)
        skipped = any(c.tag == "skipped" for c in case)
        if not skipped:
            res[name] = not failed
    return res


def summarise(out: Path, ks: list[int]) -> dict:
    per_test: dict[str, list[bool]] = {}
    zs: list[float] = []
    for k in ks:
        junit = out / f"junit-{k}.xml"
        if junit.exists():
            for name, ok in outcomes(junit).items():
                per_test.setdefault(name, []).append(ok)
        log = out / f"checks-{k}.jsonl"
        if log.exists():
            for line in log.read_text().splitlines():
                rec = json.loads(line)
                if rec.get("kind") != "greater" and "z" in rec and "tol" in rec:
                    zs.append(abs(float(rec["z"])))
    n_runs = len(ks)
    runs_all_pass = sum(
        all(per_test[t][i] for t in per_test if i < len(per_test[t]))
        for i in range(n_runs)
    )
    frac = {
        f"within_{s}": (sum(z <= s for z in zs) / len(zs) if zs else None)
        for s in (1, 2, 3)
    }
    return {
        "replicas": ks,
        "tier_passes": runs_all_pass,
        "tests": {t: f"{sum(v)}/{len(v)}" for t, v in sorted(per_test.items())},
        "failing": {t: f"{sum(v)}/{len(v)}" for t, v in per_test.items() if not all(v)},
        "n_checks": len(zs),
        "abs_z": frac,
    }


def checks_table(log: Path) -> str:
    """A markdown table of every check in one ``checks-*.jsonl`` log."""
    rows = [
        "| test | quantity | measured | reference | z | tolerance used / documented"
        " | pass |",
        "|---|---|---|---|---|---|---|",
    ]
    for line in log.read_text().splitlines():
        r = json.loads(line)
        test = r["test"].split("::", 1)[-1]
        kind = r.get("kind", "close" if "tol" in r else "below")
        if kind == "below":
            meas, ref, z, tol = f"{r['value']:.4g}", f"<= {r['bound']:.4g}", "", ""
        else:
            meas = f"{r['value']:.5g} +- {r['sem']:.2g}"
            ref = f"{r['expected']:.5g}"
            if r.get("expected_sem"):
                ref += f" +- {r['expected_sem']:.2g}"
            z = f"{r['z']:+.2f}"
            if kind == "close":
                tol = f"{r['tol']:.3g} / {r['max_tol']:.3g}"
            elif kind == "within":
                tol = f"abs(dev) + t sem = {r['worst']:.3g} / {r['target']:.3g}"
            else:
                tol = "greater by 3 sigma"
        ok = "yes" if r["passed"] else "**no**"
        rows.append(
            f"| {test} | {r['quantity']} | {meas} | {ref} | {z} | {tol} | {ok} |"
        )
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replicas", type=int, default=5)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("validation-replicas"))
    ap.add_argument("--summary-only", action="store_true")
    ap.add_argument("--table", type=Path, help="print a checks log as markdown")
    a = ap.parse_args()
    if a.table:
        print(checks_table(a.table))
        return
    a.out.mkdir(parents=True, exist_ok=True)
    ks = list(range(a.first, a.first + a.replicas))
    threads = a.threads or max(1, (os.cpu_count() or 1) // a.jobs)
    if not a.summary_only:
        pending = list(ks)
        running: list[subprocess.Popen] = []
        while pending or running:
            while pending and len(running) < a.jobs:
                running.append(run_replica(pending.pop(0), a.out, threads))
            running[0].wait()
            running = [p for p in running if p.poll() is None]
    summary = summarise(a.out, ks)
    (a.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()

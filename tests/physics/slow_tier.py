"""Run the slow validation tier test by test, resumably, on several cores.

    python -m tests.physics.slow_tier --jobs 2 --out slow-tier

Every test marked ``slow`` under ``tests/physics`` runs in a pytest process
of its own (one Numba thread), ``--jobs`` at a time, the longest first (by
the durations recorded in ``<out>``, else in collection order). Each result
is appended to ``<out>/summary.jsonl`` as it comes (test, passed, exit code,
seconds, commit, date); each check's numbers go to ``<out>/checks.jsonl``
(``VRHEO_VALIDATION_LOG``) and each test's output to ``<out>/logs/``. A
second call with the same ``<out>`` skips the tests already recorded for the
checked-out commit, so the tier, about 12 CPU-hours, can be spread over
several sittings; ``--all-commits`` skips those recorded for any commit.
``--tests`` restricts the run to node ids containing one of its
comma-separated words; ``--rerun`` runs the tests whose node ids contain one
of its words again, recorded or not (the latest record of a test counts).
The table at the end lists every recorded result. This is the hand-run tier
of docs/validation.md ("The slow tier").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def commit() -> str:
    """Short hash of the checked-out commit ("unknown" outside git)."""
    out = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
        text=True,
    )  # fmt: skip
    return out.stdout.strip() or "unknown"


def collect(marker: str, paths: list[str]) -> list[str]:
    """Node ids of the tests that ``-m marker`` selects under ``paths``."""
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-m", marker, "--collect-only", "-q",
         "-p", "no:cacheprovider", *paths],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return [ln for ln in out.stdout.splitlines() if "::" in ln]


def records(out: Path) -> list[dict]:
    """Every result recorded in ``<out>/summary.jsonl``."""
    path = out / "summary.jsonl"
    if not path.exists():
        return []
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]


def run_test(node: str, marker: str, out: Path, lock: threading.Lock) -> dict:
    """Run one test in its own pytest process and record its result."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1", VRHEO_THREADS="1")
    env["VRHEO_VALIDATION_LOG"] = str(out / "checks.jsonl")
    name = "".join(c if c.isalnum() or c in "-_." else "_" for c in node)
    here = commit()  # the code the test imports: the checkout when it starts
    t0 = time.time()
    with open(out / "logs" / f"{name}.log", "w", encoding="utf-8") as log:
        rc = subprocess.call(
            [sys.executable, "-m", "pytest", "-m", marker, "-s", "-q",
             "-p", "no:cacheprovider", "-p", "no:xdist", node],
            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
        )  # fmt: skip
    rec = {
        "test": node, "passed": rc == 0, "rc": rc,
        "seconds": round(time.time() - t0, 1), "commit": here,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }  # fmt: skip
    with lock, open(out / "summary.jsonl", "a", encoding="utf-8") as f:
        f.write(json.dumps(rec) + "\n")
    print(f"{'PASS' if rec['passed'] else 'FAIL'} {node} ({rec['seconds']:.0f} s)")
    return rec


def main(argv: list[str] | None = None) -> int:
    """Run the tier (or what is left of it) and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="slow-tier")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tests", default="", help="comma-separated node-id words")
    ap.add_argument("--all-commits", action="store_true")
    ap.add_argument(
        "--rerun", default="", help="comma-separated node-id words: run these "
        "again even where a result is recorded",
    )  # fmt: skip
    ap.add_argument("--marker", default="slow", help=argparse.SUPPRESS)
    ap.add_argument("--paths", default="tests/physics", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    here = commit()
    before = records(out)
    done = {r["test"] for r in before if args.all_commits or r["commit"] == here}
    seconds = {r["test"]: r["seconds"] for r in before}
    words = [w for w in args.tests.split(",") if w]
    again = [w for w in args.rerun.split(",") if w]
    done = {t for t in done if not any(w in t for w in again)}
    todo = [
        t for t in collect(args.marker, args.paths.split(","))
        if t not in done and (not words or any(w in t for w in words))
    ]  # fmt: skip
    todo.sort(key=lambda t: -seconds.get(t, 0.0))
    print(f"{len(todo)} test(s) to run on commit {here}, {args.jobs} at a time")
    lock = threading.Lock()

    def worker() -> None:
        while True:
            with lock:
                if not todo:
                    return
                node = todo.pop(0)
            run_test(node, args.marker, out, lock)

    threads = [threading.Thread(target=worker) for _ in range(max(1, args.jobs))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    recs = records(out)
    for r in recs:
        verdict = "PASS" if r["passed"] else "FAIL"
        print(f"{verdict} {r['seconds']:8.0f} s  {r['commit']}  {r['test']}")
    latest = {r["test"]: r["passed"] for r in recs}
    return 0 if all(latest.values()) else 1


if __name__ == "__main__":
    sys.exit(main())

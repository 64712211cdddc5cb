"""Run examples in full and record what their headers quote.

    python tools/record_examples.py polymer_solution open_boundary [--workers 1]

Each example runs as a user would run it (``vrheo run FILE`` or ``vrheo sweep
FILE``) into a scratch folder; the record ``docs/records/examples/<name>.json``
keeps the date, commit, thread count, machine, command, wall time and every
reported quantity with its error (one entry per sweep member). The example
headers quote these records.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tomllib
from datetime import date
from pathlib import Path

from vrheo.io.outputs import git_hash

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "docs" / "records" / "examples"


def _quantities(results: dict) -> dict[str, list[float | None]]:
    """``{key: [value, error]}`` of every scalar the run reported."""
    out: dict[str, list[float | None]] = {}
    for key, q in results.get("results", {}).items():
        if isinstance(q, dict) and isinstance(q.get("value"), (int, float)):
            out[key] = [q["value"], q.get("error")]
    return out


def _members(folder: Path, is_sweep: bool) -> dict[str, dict]:
    if not is_sweep:
        return {"run": _quantities(json.loads((folder / "results.json").read_text()))}
    members = {}
    for res in sorted(folder.glob("members/*/results.json")):
        members[res.parent.name] = _quantities(json.loads(res.read_text()))
    return members


def record(name: str, workers: int) -> Path:
    """Run one example in full; write and return its record."""
    path = ROOT / "examples" / f"{name}.toml"
    is_sweep = "sweep" in tomllib.loads(path.read_text())
    threads = os.environ.get("NUMBA_NUM_THREADS", str(os.cpu_count()))
    # the code that runs, before anything can change
    commit = git_hash(ROOT) or "unknown"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / name
        cmd = ["vrheo", "sweep" if is_sweep else "run", f"examples/{name}.toml"]
        if is_sweep:
            cmd += ["--workers", str(workers)]
        argv = [sys.executable, "-m", "vrheo.cli.main", *cmd[1:], "--out", str(out)]
        start = time.perf_counter()
        proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"{name}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
        doc = {
            "example": name,
            "date": date.today().isoformat(),
            "commit": commit,
            "command": " ".join(cmd),
            "threads_per_process": threads,
            "workers": workers if is_sweep else 1,
            "machine": f"{platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} cores",
            "wall_s": round(wall, 1),
            "members": _members(out, is_sweep),
        }
    RECORDS.mkdir(parents=True, exist_ok=True)
    target = RECORDS / f"{name}.json"
    target.write_text(json.dumps(doc, indent=1) + "\n")
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+", help="example names (no .toml)")
    parser.add_argument("--workers", type=int, default=1, help="sweep workers")
    args = parser.parse_args(argv)
    for name in args.names:
        print(f"{name}: {record(name, args.workers)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

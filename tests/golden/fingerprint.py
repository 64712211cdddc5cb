"""Fingerprints of short example runs: the guard of behaviour-neutral changes.

A fingerprint is the SHA-256 of a run folder's final state (every array of
``final_state.npz``), of ``results.json`` without its ``performance`` block
(wall-clock figures) and of ``time_series.csv``. Two builds of vrheo that
give the same fingerprints for every example produce bitwise-identical runs.
Each array of the state also has a short hash of its own (``arrays``), so
that a mismatch names the arrays that differ (:func:`describe_mismatch`).

Record new golden values (only when a change of behaviour is intended, and
say so in the commit) with::

    python -m tests.golden.fingerprint --record
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
GOLDEN = Path(__file__).with_name("examples.json")


def example_files() -> list[Path]:
    """The single-run examples (sweep files are covered by their members)."""
    files = sorted(EXAMPLES.glob("*.toml"))
    return [f for f in files if "sweep" not in tomllib.loads(f.read_text())]


def steps_for(path: Path) -> int:
    """A few dozen steps; the 64 000-particle 3D example runs 4."""
    return 4 if "3d" in path.stem else 30


def environment() -> dict[str, str]:
    """Versions the floating-point results depend on."""
    import numba
    import scipy

    return {
        "python": ".".join(map(str, sys.version_info[:2])),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
    }


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def folder_fingerprint(run_dir: Path) -> dict[str, Any]:
    """Hashes of the final state, results (less performance) and time series,
    and a short hash of each state array (``arrays``)."""
    h = hashlib.sha256()
    arrays = {}
    with np.load(run_dir / "final_state.npz") as z:
        for key in sorted(z.files):
            a = np.ascontiguousarray(z[key])
            data = f"{key}:{a.dtype.str}:{a.shape}".encode() + a.tobytes()
            h.update(data)
            arrays[key] = _sha(data)[:16]
    res = json.loads((run_dir / "results.json").read_text())
    res.pop("performance", None)
    res.get("results", {}).pop("performance", None)
    out = {
        "state": h.hexdigest(),
        "results": _sha(json.dumps(res, sort_keys=True).encode()),
        "arrays": arrays,
    }
    series = run_dir / "time_series.csv"
    if series.exists():
        out["time_series"] = _sha(series.read_bytes())
    return out


def describe_mismatch(got: dict, want: dict) -> str:
    """Which parts of two fingerprints differ, naming the state's arrays
    (an empty string when they are equal)."""
    keys = (set(got) | set(want)) - {"arrays"}
    parts = sorted(k for k in keys if got.get(k) != want.get(k))
    a, b = got.get("arrays", {}), want.get("arrays", {})
    names = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    if not parts and not names:
        return ""
    text = f"fingerprint differs in: {', '.join(parts) or 'none of the totals'}"
    if names:
        text += f"; state arrays that differ: {', '.join(names)}"
    return text


def run_example(path: Path, out: Path) -> dict[str, Any]:
    """Run ``path`` for :func:`steps_for` steps into ``out``; its fingerprint."""
    from vrheo.cli.main import main

    code = main(["run", str(path), "--steps", str(steps_for(path)), "--out", str(out)])
    if code != 0:
        raise RuntimeError(f"{path.name}: vrheo run exited {code}")
    return folder_fingerprint(out)


def record(only: list[str] | None = None) -> None:
    """Run every example (or those named in ``only``, keeping the others'
    recorded values) and write the golden fingerprints."""
    table = json.loads(GOLDEN.read_text())["examples"] if only else {}
    with tempfile.TemporaryDirectory() as tmp:
        for f in example_files():
            if only and f.stem not in only:
                continue
            table[f.stem] = run_example(f, Path(tmp) / f.stem)
            print(f.stem, table[f.stem]["state"][:12], flush=True)
    doc = {"environment": environment(), "steps": "30 (3D: 4)", "examples": table}
    GOLDEN.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    if "--record" in sys.argv:
        # --record [NAME ...]: only the named examples (new ones, say)
        names = [a for a in sys.argv[1:] if a != "--record"]
        record(names or None)
    else:
        print(__doc__)

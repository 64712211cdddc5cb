"""benchmarks/compare_lammps.py: a smoke run, with or without the lammps wheel."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_compare_lammps_quick_runs_or_says_lammps_is_missing():
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "compare_lammps.py"), "--quick"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    out = res.stdout
    if "LAMMPS is not installed" in out:
        return
    for dim in ("2D", "3D"):
        line = next(x for x in out.splitlines() if x.startswith(dim))
        assert float(line.split("vrheo/LAMMPS")[1].split()[0]) > 0

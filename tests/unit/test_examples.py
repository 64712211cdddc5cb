"""Every example runs for a few steps (``--steps 10``) and every sweep checks.

A smoke test: each file validates, builds its system, integrates, samples and
writes its run folder. The 3D example runs 2 steps (64 000 particles).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FILES = sorted(EXAMPLES.glob("*.toml"))
RUNS = [f for f in FILES if "sweep" not in tomllib.loads(f.read_text())]
SWEEPS = [f for f in FILES if f not in RUNS]


def vrheo(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "vrheo.cli.main", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=170,
    )  # fmt: skip


def test_there_are_examples_with_headers():
    assert len(RUNS) >= 5 and SWEEPS
    for f in FILES:
        head = f.read_text().splitlines()[:3]
        assert all(line.startswith("#") for line in head), f.name
        assert "minute" in f.read_text().split("name =")[0] or "s on" in f.read_text()


@pytest.mark.parametrize("path", RUNS, ids=[f.stem for f in RUNS])
def test_example_runs_a_few_steps(tmp_path, path, capsys):
    # in-process (the CLI's own subprocess tests are in test_cli.py): saves
    # the interpreter start and imports of each example
    from vrheo.cli.main import main

    steps = "2" if "3d" in path.stem else "10"
    out = tmp_path / path.stem
    code = main(["run", str(path), "--steps", steps, "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.out + captured.err
    res = json.loads((out / "results.json").read_text())
    assert res["finished"] and res["step"] == int(steps)
    assert (out / "report.html").exists()


@pytest.mark.parametrize("path", SWEEPS, ids=[f.stem for f in SWEEPS])
def test_sweep_example_checks(tmp_path, path):
    r = vrheo("check", str(path), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "ok: the sweep file is valid" in r.stdout


def test_hmm_channel_example_quick(tmp_path):
    """The Python-API coupling example, its one-minute version."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "hmm_channel", EXAMPLES / "hmm_channel.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--quick", "--out", str(tmp_path)]) == 0
    rec = json.loads((tmp_path / "hmm_channel.json").read_text())
    assert rec["micro_calls"] == 4 * 6 and (tmp_path / "hmm_channel.png").exists()
    assert 0 < rec["analysis"]["centre_ratio"] < 2


@pytest.mark.parametrize("name", ["python_api_shear", "python_api_user_field"])
def test_python_api_examples_run_a_few_hundred_steps(name, capsys):
    """The Python-API guide's scripts (no TOML), 300 steps each."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--steps", "300"]) == 0
    out = capsys.readouterr().out
    assert "value" in out and "error" in out
    assert ("eta_s" in out) if name == "python_api_shear" else ("sigma_xy" in out)


def test_melt_linear_viscoelasticity_example_quick(tmp_path):
    """The melt's Green-Kubo / SAOS / creep example, its one-minute version:
    every part runs and the comparison record holds every block."""
    import importlib.util

    path = EXAMPLES / "melt_linear_viscoelasticity.py"
    spec = importlib.util.spec_from_file_location("melt_lve", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--quick", "--out", str(tmp_path)]) == 0
    rec = json.loads((tmp_path / "record.json").read_text())
    assert rec["green_kubo"]["blocks"] == 4
    split = rec["green_kubo"]["eta_0_by_channel"]
    assert len(split["per_block"]["shear"]) == 4
    # the two channels' halves of eta_0 add up to the total, block by block
    total = sum(split["per_block"]["normal"]) + sum(split["per_block"]["shear"])
    assert abs(total / 2 - 4 * rec["green_kubo"]["eta_0"][0]) < 1e-9 * abs(total)
    assert rec["saos_vs_green_kubo"][0]["omega"] == 10.0
    assert "G_prime_ratio" in rec["window"][0]
    assert rec["creep"][0]["creep_rate"][0] > 0

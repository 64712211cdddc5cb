"""Checkpoints: atomic writes, exact in-process restart, resume after SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from vrheo.experiment import Experiment
from vrheo.io.checkpoint import (
    atomic_write_text,
    latest_checkpoint,
    list_checkpoints,
    load_checkpoint,
    save_checkpoint,
)
from vrheo.io.config import validate_experiment


def small_cfg(**run):
    return validate_experiment(
        {
            "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
            "run": {"steps": 120, "seed": 5, **run},
            "measurement": {"equilibration": 20, "sample_every": 10, "bins": 4},
        }
    )


def test_atomic_write_leaves_no_temp_and_keeps_newest(tmp_path):
    atomic_write_text(tmp_path / "a.txt", "one")
    atomic_write_text(tmp_path / "a.txt", "two")
    assert (tmp_path / "a.txt").read_text() == "two"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]
    for step in (10, 20, 30):
        save_checkpoint(tmp_path, step, {"x": np.arange(step)}, "cfg", keep=2)
    names = [p.name for p in list_checkpoints(tmp_path)]
    assert names == ["checkpoint_000000000020.npz", "checkpoint_000000000030.npz"]
    # a torn temp file (killed writer) is ignored
    (tmp_path / "checkpoints" / ".checkpoint_000000000040.npz.x.tmp").write_bytes(b"")
    arrays, text = load_checkpoint(latest_checkpoint(tmp_path))
    assert text == "cfg" and arrays["x"].size == 30
    assert int(arrays["checkpoint_step"]) == 30


FLOWS = {
    "equilibrium": {},
    "lees_edwards": {
        "flow": {"preset": "simple_shear", "gamma_dot": 1.0, "method": "lees_edwards"}
    },
    "tracer_droplet": {
        "measurement": {
            "equilibration": 20,
            "sample_every": 10,
            "bins": 4,
            "tracer_radius": 0.6,
        },
    },
    "boundary_extension": {
        "geometry": {"dim": 2, "l": 1.6, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        "flow": {"preset": "planar_extension", "epsilon_dot": 1.0, "N_u": 7},
    },
    # FENE chains: bond table, chain samples and histograms in the checkpoint
    "melt_lees_edwards": {
        "fluid": {"chains": {"N": 4}},
        "flow": {"preset": "simple_shear", "gamma_dot": 1.0, "method": "lees_edwards"},
    },
    "solution_boundary_shear": {
        "fluid": {"chains": {"N": 4, "phi_p": 0.3}},
        "geometry": {"dim": 2, "l": 1.6, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        "flow": {"preset": "simple_shear", "gamma_dot": 1.0, "N_u": 7},
    },
    # time-dependent protocols: drive, controller and correlators in the state
    "oscillatory_homogeneous_lees_edwards": {
        "flow": {"preset": "simple_shear", "gamma_dot": 2.0, "method": "lees_edwards"},
        "protocol": {"kind": "oscillatory", "omega": 40.0, "drive": "homogeneous"},
    },
    "creep_boundary_shear": {
        "geometry": {"dim": 2, "l": 1.6, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        "flow": {"preset": "simple_shear", "gamma_dot": 1.0, "N_u": 7},
        "protocol": {"kind": "creep", "stress": 3.0, "response_time": 0.01},
    },
    "step_boundary_extension": {
        "geometry": {"dim": 2, "l": 1.6, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        "flow": {"preset": "planar_extension", "epsilon_dot": 1.0},
        "protocol": {"kind": "step", "strain": 0.05, "pulse": 0.02},
    },
    "green_kubo_equilibrium": {
        "measurement": {
            "equilibration": 20,
            "sample_every": 10,
            "bins": 4,
            "green_kubo": True,
            "green_kubo_blocks": 2,
        },
    },
}


def flow_cfg(name):
    d = {
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "run": {"steps": 120, "seed": 5},
        "measurement": {"equilibration": 20, "sample_every": 10, "bins": 4},
    }
    d.update(FLOWS[name])
    return validate_experiment(d)


@pytest.mark.parametrize("flow", sorted(FLOWS))
def test_state_dict_restart_is_bitwise(tmp_path, flow):
    ref = Experiment(flow_cfg(flow))
    ref.run_to(120)
    a = Experiment(flow_cfg(flow))
    a.run_to(73)
    path = save_checkpoint(tmp_path, a.step, a.state_dict(), "cfg")
    b = Experiment(flow_cfg(flow))
    b.load_state_dict(load_checkpoint(path)[0])
    b.run_to(120)
    ra, rb = ref.state_dict(), b.state_dict()
    assert ra.keys() == rb.keys()
    for k in ra:
        np.testing.assert_array_equal(ra[k], rb[k], err_msg=k)
    # NaN-tolerant comparison (errors of fitted gradients are NaN)
    assert json.dumps(ref.results(False), sort_keys=True) == json.dumps(
        b.results(False), sort_keys=True
    )


def _vrheo(args, cwd, **kw):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "vrheo.cli.main", *args],
        cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        **kw,
    )  # fmt: skip


RUN = """\
[geometry]
dim = 2
l = 3.2
dx = 0.2
[run]
steps = 3000
seed = 11
checkpoint_every = 100
[measurement]
equilibration = 200
sample_every = 10
bins = 4
[output]
trajectory_every = 500
report = false
"""


def test_resume_after_sigkill_equals_uninterrupted_run(tmp_path):
    f = tmp_path / "exp.toml"
    f.write_text(RUN)
    full = tmp_path / "full"
    p = _vrheo(["run", str(f), "--out", str(full)], tmp_path)
    out, err = p.communicate(timeout=150)
    assert p.returncode == 0, err
    killed = tmp_path / "killed"
    p = _vrheo(["run", str(f), "--out", str(killed)], tmp_path)
    deadline = time.time() + 120
    while time.time() < deadline:
        ck = latest_checkpoint(killed)
        if ck is not None and int(ck.name[11:23]) >= 300:
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=30)
    assert p.returncode == -signal.SIGKILL, "the run ended before it was killed"
    man = json.loads((killed / "manifest.json").read_text())
    assert man["status"] == "running"
    assert not (killed / "final_state.npz").exists()
    r = _vrheo(["resume", str(killed)], tmp_path)
    out, err = r.communicate(timeout=150)
    assert r.returncode == 0, err
    a = np.load(full / "final_state.npz")
    b = np.load(killed / "final_state.npz")
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    ra = json.loads((full / "results.json").read_text())["results"]
    rb = json.loads((killed / "results.json").read_text())["results"]
    assert ra == rb
    assert (full / "time_series.csv").read_text() == (
        killed / "time_series.csv"
    ).read_text()
    import gsd.hoomd

    with (
        gsd.hoomd.open(str(full / "trajectory.gsd")) as t1,
        gsd.hoomd.open(str(killed / "trajectory.gsd")) as t2,
    ):
        assert [int(x.configuration.step) for x in t1] == [
            int(x.configuration.step) for x in t2
        ]
        np.testing.assert_array_equal(
            t1[-1].particles.position, t2[-1].particles.position
        )
    man = json.loads((killed / "manifest.json").read_text())
    assert man["status"] == "finished" and man["resumed_at_steps"][0] >= 300


def test_resume_of_a_finished_run_is_a_no_op(tmp_path):
    f = tmp_path / "exp.toml"
    f.write_text(
        RUN.replace("steps = 3000", "steps = 100").replace(
            "equilibration = 200", "equilibration = 20"
        )
    )
    run = tmp_path / "r"
    p = _vrheo(["run", str(f), "--out", str(run)], tmp_path)
    p.communicate(timeout=120)
    assert p.returncode == 0
    stamp = (run / "final_state.npz").stat().st_mtime_ns
    r = _vrheo(["resume", str(run)], tmp_path)
    r.communicate(timeout=120)
    assert r.returncode == 0
    assert (run / "final_state.npz").stat().st_mtime_ns == stamp


@pytest.mark.parametrize("bad", ["missing", "not_a_run"])
def test_resume_refuses_non_run_folders(tmp_path, bad):
    target = tmp_path / bad
    if bad == "not_a_run":
        target.mkdir()
    r = _vrheo(["resume", str(target)], tmp_path)
    _, err = r.communicate(timeout=60)
    assert r.returncode == 2 and "not a vrheo run folder" in err

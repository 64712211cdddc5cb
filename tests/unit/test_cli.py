"""The vrheo command line end to end, through subprocesses.

Every run is tiny (256 particles, a few hundred steps) and single-threaded.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SMALL = """\
name = "tiny"
[geometry]
dim = 2
l = 3.2
dx = 0.2
[run]
steps = {steps}
seed = 3
checkpoint_every = {ckpt}
[measurement]
equilibration = 50
sample_every = 10
bins = 4
[output]
trajectory_every = {traj}
"""


def vrheo(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "vrheo.cli.main", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def write(tmp: Path, text: str, name: str = "exp.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


# -- bad input: exit 2, one line naming the key, no run folder -------------------
GOOD_GEOM = "[geometry]\ndim = 2\nl = 3.2\ndx = 0.2\n[run]\nsteps = 10\n"
BAD = {
    "unknown_key": (GOOD_GEOM + "[fluid]\netaa = 3.0\n", "fluid.etaa"),
    "wrong_type": (GOOD_GEOM + '[fluid]\neta = "three"\n', "fluid.eta"),
    "zero_viscosity": (GOOD_GEOM + "[fluid]\neta = 0.0\n", "fluid.eta"),
    "negative_viscosity": (GOOD_GEOM + "[fluid]\neta = -3.0\n", "fluid.eta"),
    "dx_not_below_h": (GOOD_GEOM + "[fluid]\nh = 0.15\n", "geometry.dx"),
    "negative_l_bc": (
        "[geometry]\ndim = 2\nl = 3.2\ndx = 0.2\nl_bc = -1.0\n[run]\nsteps = 10\n",
        "geometry.l_bc",
    ),
    "box_below_one_cell": (
        "[geometry]\ndim = 2\nl = 1.0\ndx = 0.2\n[run]\nsteps = 10\n",
        "geometry.l",
    ),
    "unreadable_field_file": (
        "[geometry]\ndim = 2\nl = 3.2\ndx = 0.2\nl_bc = 1.6\n"
        '[flow]\nfield_file = "nowhere.npy"\n[run]\nsteps = 10\n',
        "flow.field_file",
    ),
    "protocol_key_of_another_kind": (
        "[geometry]\ndim = 2\nl = 3.2\ndx = 0.2\nl_bc = 1.6\n"
        '[flow]\npreset = "simple_shear"\ngamma_dot = 1.0\n'
        '[protocol]\nkind = "startup"\nomega = 2.0\n[run]\nsteps = 10\n',
        "protocol.omega",
    ),
    "overflowing_density": (GOOD_GEOM + "[fluid]\nrho0 = 1e308\n", "fluid.rho0"),
    "overflowing_sound_speed": (GOOD_GEOM + "[fluid]\nc = 1e308\n", "fluid.c"),
    "overflowing_box_edge": (
        "[geometry]\ndim = 2\nl = 1e308\ndx = 0.2\n[run]\nsteps = 10\n",
        "geometry.l",
    ),
    "field_wrong_shape": (
        "[geometry]\ndim = 2\nl = 3.2\ndx = 0.2\nl_bc = 1.6\n"
        '[flow]\nfield_file = "field.npy"\n[run]\nsteps = 10\n',
        "flow.field_file",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_and_writes_nothing(tmp_path, case, capsys, monkeypatch):
    text, key = BAD[case]
    monkeypatch.chdir(tmp_path)
    np.save(tmp_path / "field.npy", np.zeros((3, 3, 3)))  # 2D needs (n, n, 2)
    f = write(tmp_path, text)
    out = tmp_path / "run"
    r = vrheo("run", str(f), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, r.stderr
    assert key in errors[0]
    assert not out.exists()
    assert not (tmp_path / "runs").exists()
    # check, in-process (same code path, no interpreter start)
    from vrheo.cli.main import main

    assert main(["check", str(f)]) == 2
    assert key in capsys.readouterr().err


def test_check_prints_derived_quantities(tmp_path):
    f = write(
        tmp_path,
        "[geometry]\ndim = 2\nl = 3.2\nl_bc = 1.6\nl_0 = 1.0\ndx = 0.2\n"
        '[flow]\npreset = "simple_shear"\ngamma_dot = 1.0\n[run]\nsteps = 100\n',
    )
    r = vrheo("check", str(f), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for word in (
        "particles N",
        "N_core / N_bc / N_0",
        "stability limit",
        "Re =",
        "Ma =",
        "Pe =",
    ):
        assert word in r.stdout
    assert "l_0" not in r.stderr  # shear: no extension warning
    assert not (tmp_path / "runs").exists()


def test_warning_is_printed_with_reason(tmp_path):
    f = write(
        tmp_path,
        "[geometry]\ndim = 2\nl = 3.2\nl_bc = 0.8\ndx = 0.2\n"
        '[flow]\npreset = "simple_shear"\ngamma_dot = 1.0\n[run]\nsteps = 100\n',
    )
    r = vrheo("check", str(f), cwd=tmp_path)
    assert r.returncode == 0
    assert "warning: geometry.l_bc = 0.8 < 2h" in r.stderr


def test_run_writes_the_run_folder_and_report(tmp_path):
    f = write(tmp_path, SMALL.format(steps=200, ckpt=100, traj=100))
    out = tmp_path / "run"
    r = vrheo("run", str(f), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "kT" in r.stdout and "±" in r.stdout
    assert "\r" not in r.stdout  # no progress bar when stdout is a pipe
    for name in (
        "config.resolved.toml",
        "manifest.json",
        "results.json",
        "time_series.csv",
        "profiles.h5",
        "trajectory.gsd",
        "report.html",
    ):
        assert (out / name).exists(), name
    man = json.loads((out / "manifest.json").read_text())
    assert man["seed"] == 3 and man["threads"] == 1 and man["status"] == "finished"
    assert man["vrheo_version"]
    deps = man["dependency_versions"]
    assert all(deps[k] for k in ("scipy", "pymbar", "pydantic", "gsd", "numba"))
    res = json.loads((out / "results.json").read_text())
    kT = res["results"]["kT"]
    assert 0.7 < kT["value"] < 1.2 and kT["error"] > 0
    assert res["main_quantity"] == "kT"
    # series: one row per sample, header first
    lines = (out / "time_series.csv").read_text().splitlines()
    assert lines[0].startswith("step,time,kT") and len(lines) == 1 + 20
    # GSD frames (OVITO reads the HOOMD schema)
    import gsd.hoomd

    with gsd.hoomd.open(str(out / "trajectory.gsd")) as t:
        assert [int(fr.configuration.step) for fr in t] == [0, 100, 200]
        assert t[0].particles.N == 256
        assert np.all(t[0].log["particles/region"] == 0)  # a periodic box: "core"
    # refusal to overwrite, exit 2
    again = vrheo("run", str(f), "--out", str(out), cwd=tmp_path)
    assert again.returncode == 2 and "exists" in again.stderr
    # report rebuilt without re-simulating, PNGs embedded
    (out / "report.html").unlink()
    rep = vrheo("report", str(out), cwd=tmp_path)
    assert rep.returncode == 0, rep.stderr
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 3
    assert 'src="http' not in html and "kT" in html


def test_steps_override(tmp_path):
    f = write(tmp_path, SMALL.format(steps=100000, ckpt=0, traj=0))
    out = tmp_path / "run"
    r = vrheo("run", str(f), "--out", str(out), "--steps", "20", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads((out / "results.json").read_text())
    assert res["step"] == 20 and res["n_steps"] == 20


def test_sweep_on_local_dask_cluster_and_no_rerun(tmp_path):
    f = write(
        tmp_path,
        SMALL.format(steps=150, ckpt=0, traj=0)
        + '[sweep]\n"fluid.eta" = [2.0, 4.0]\nreplicas = 1\n',
        "sweep.toml",
    )
    out = tmp_path / "sw"
    r = vrheo(
        "sweep", str(f), "--out", str(out), "--workers", "2", cwd=tmp_path, timeout=170
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "local Dask cluster: 2 worker(s)" in r.stdout
    assert "[1/2] member" in r.stdout and "[2/2] member" in r.stdout  # progress
    summary = json.loads((out / "sweep_results.json").read_text())
    assert [row["status"] for row in summary["table"]] == ["finished"] * 2
    assert summary["flow_curve"]["x"] == [2.0, 4.0]
    assert all(e > 0 for e in summary["flow_curve"]["error"])
    import pandas as pd

    flat = pd.read_csv(out / "sweep_table.csv")  # one row per member
    assert list(flat["member"]) == ["eta=2_r0", "eta=4_r0"]
    assert list(flat["fluid.eta"]) == [2.0, 4.0]
    qty = summary["main_quantity"]
    assert {qty, f"{qty}_error", "status"} <= set(flat.columns)
    assert np.allclose(
        flat[qty], [r["results"][qty]["value"] for r in summary["table"]]
    )
    member = out / "members" / "eta=2_r0"
    stamp = (member / "results.json").stat().st_mtime_ns
    # an interrupted sweep resumed: finished members are not rerun
    again = vrheo(
        "sweep", str(f), "--out", str(out), "--workers", "2", cwd=tmp_path, timeout=170
    )
    assert again.returncode == 0
    assert (member / "results.json").stat().st_mtime_ns == stamp
    assert (out / "report.html").exists()


def test_calibrate_prints_decay_and_bc_check(tmp_path):
    f = write(
        tmp_path,
        "[geometry]\ndim = 2\nl = 3.2\nl_bc = 1.6\nl_0 = 0.8\ndx = 0.2\n"
        '[flow]\npreset = "simple_shear"\ngamma_dot = 1.0\n[run]\nsteps = 100\n',
    )
    js = tmp_path / "cal.json"
    r = vrheo(
        "calibrate",
        str(f),
        "--decay-steps",
        "40",
        "--bc-steps",
        "100",
        "--json",
        str(js),
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert "velocity decay" in r.stdout and "Omega_bc check" in r.stdout
    res = json.loads(js.read_text())
    ratio = res["decay"]["ratio"]
    assert ratio[0] == 1.0 and 0.8 < ratio[-1] < 1.0  # viscous decay
    assert res["bc"]["ratio"] > 0.5


CHROMIUM = next(
    (c for c in ("chromium", "chromium-browser", "google-chrome") if shutil.which(c)),
    None,
)
PROBE = (
    "<script>window.addEventListener('load', () => {"
    "const imgs = [...document.images];"
    "const bad = imgs.filter(i => !i.complete || i.naturalWidth === 0).length;"
    "document.title = 'IMAGES ' + imgs.length + ' BROKEN ' + bad;});</script>"
)


def _chromium_image_count(html_path: Path) -> tuple[int, int]:
    r = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
         "--virtual-time-budget=5000", "--dump-dom", html_path.as_uri()],
        capture_output=True, text=True, timeout=90,
    )  # fmt: skip
    m = re.search(r"<title>IMAGES (\d+) BROKEN (\d+)</title>", r.stdout)
    assert m, r.stdout[-2000:] + r.stderr[-2000:]
    return int(m.group(1)), int(m.group(2))


@pytest.mark.browser
@pytest.mark.skipif(
    CHROMIUM is None,
    reason="headless Chromium is not installed (Debian packages chromium and "
    "chromium-driver); the report's images are not checked in a browser",
)
def test_report_renders_in_headless_chromium(tmp_path):
    f = write(tmp_path, SMALL.format(steps=120, ckpt=0, traj=0))
    out = tmp_path / "run"
    r = vrheo("run", str(f), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    html = (out / "report.html").read_text()
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("</body>", PROBE + "</body>"))
    n, broken = _chromium_image_count(probe)
    assert n >= 3 and broken == 0
    # the probe itself detects a broken image
    probe.write_text(
        html.replace("</body>", PROBE + '<img src="data:image/png;base64,AAAA"></body>')
    )
    assert _chromium_image_count(probe) == (n + 1, 1)


# -- a folder in use is refused --------------------------------------------------
def test_a_second_process_on_a_locked_folder_is_refused_with_exit_2(tmp_path):
    from vrheo.io.lock import LOCK_NAME, FolderLock

    f = write(tmp_path, SMALL.format(steps=60, ckpt=30, traj=0))
    out = tmp_path / "run"
    assert vrheo("run", str(f), "--out", str(out), cwd=tmp_path).returncode == 0

    def files():  # every file but the lock (the holder writes its pid)
        return sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*")
                      if p.name != LOCK_NAME)  # fmt: skip

    before = files()
    with FolderLock(out):  # another process works in the folder
        for args in (("run", str(f), "--out", str(out), "--overwrite"),
                     ("resume", str(out))):  # fmt: skip
            r = vrheo(*args, cwd=tmp_path)
            assert r.returncode == 2, r.stdout + r.stderr
            assert "in use by another vrheo process" in r.stderr
            assert len(r.stderr.strip().splitlines()) == 1
        sweep = write(tmp_path, SMALL.format(steps=60, ckpt=0, traj=0)
                      + '[sweep]\n"fluid.eta" = [2.0]\n', "sweep.toml")  # fmt: skip
        r = vrheo("sweep", str(sweep), "--out", str(out), "--workers", "1",
                  cwd=tmp_path)  # fmt: skip
        assert r.returncode == 2 and "in use" in r.stderr
    assert files() == before
    # released: the run folder is usable again, its lock file left in place
    r = vrheo("run", str(f), "--out", str(out), "--overwrite", cwd=tmp_path)
    assert r.returncode == 0 and (out / LOCK_NAME).exists()


def test_a_failed_sweep_member_keeps_its_traceback(tmp_path):
    from vrheo.experiment.sweep import TRACEBACK_NAME, run_sweep_member

    bad = {"geometry": {"dim": 2, "l": [3.2]}, "run": {"steps": -5}}
    row = run_sweep_member(bad, str(tmp_path / "m"))
    assert row["status"] == "failed" and row["traceback"]
    text = (tmp_path / "m" / TRACEBACK_NAME).read_text()
    assert "Traceback" in text and "run.steps" in text


def test_flat_sweep_table_csv_and_parquet(tmp_path):
    import pandas as pd

    from vrheo.experiment.sweep import write_flat_table

    table = [
        {"member": "a", "replica": 0, "status": "finished", "overrides": {"x": 1.0},
         "results": {"eta": {"value": 2.0, "error": 0.1}}},
        {"member": "b", "replica": 0, "status": "failed", "error": "E: boom",
         "overrides": {"x": 2.0}, "results": {}},
    ]  # fmt: skip
    paths = write_flat_table(table, tmp_path)
    df = pd.read_csv(tmp_path / "sweep_table.csv")
    assert list(df["member"]) == ["a", "b"] and df["eta_error"][0] == 0.1
    assert np.isnan(df["eta"][1]) and df["error"][1] == "E: boom"
    pytest.importorskip("pyarrow")
    assert pd.read_parquet(paths[1]).shape == df.shape


def test_gsd_frames_carry_each_particles_region(tmp_path):
    import gsd.hoomd

    from vrheo.experiment import Experiment
    from vrheo.flow.domain import REGION_BC, REGION_BUFFER, REGION_CORE
    from vrheo.io.outputs import REGION_CODES

    assert (REGION_CODES["core"], REGION_CODES["shell"], REGION_CODES["buffer"]) == (
        REGION_CORE, REGION_BC, REGION_BUFFER)  # fmt: skip
    exp = Experiment.from_parts(
        geometry={"dim": 2, "l": [1.6], "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": 1.0},
        run={"steps": 20, "threads": 1},
        output={"trajectory_every": 10},
    )
    exp.open_trajectory(tmp_path)
    exp.run_to()
    with gsd.hoomd.open(str(tmp_path / "trajectory.gsd")) as t:
        fr = t[-1]
    region = fr.log["particles/region"]
    assert region.shape == (fr.particles.N,)
    assert set(np.unique(region)) == {0, 1, 2}
    # in tag order, as the positions: the core is the box's centre
    pos = fr.particles.position[:, :2]
    assert np.all(np.abs(pos[region == 0]) < 0.8 + 1e-6)
    assert exp.domain is not None
    want = exp.domain.classify(exp.sim.state.pos)
    by_tag = np.empty_like(want)
    by_tag[exp.sim.state.tag] = want
    assert np.array_equal(region, by_tag)


# -- start from a GSD frame --------------------------------------------------------
def test_a_run_starts_from_the_last_frame_of_a_finished_run(tmp_path):
    import gsd.hoomd

    f = write(tmp_path, SMALL.format(steps=100, ckpt=0, traj=50))
    first = tmp_path / "first"
    assert vrheo("run", str(f), "--out", str(first), cwd=tmp_path).returncode == 0
    with gsd.hoomd.open(str(first / "trajectory.gsd")) as t:
        last = t[-1]
    text = f.read_text().replace(
        "[run]\n", f'[run]\ninitial_state = "{first / "trajectory.gsd"}"\n'
    )
    g = write(tmp_path, text, "again.toml")
    second = tmp_path / "second"
    r = vrheo("run", str(g), "--out", str(second), "--steps", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with gsd.hoomd.open(str(second / "trajectory.gsd")) as t:
        start = t[0]
    assert np.allclose(start.particles.position, last.particles.position, atol=1e-5)
    assert np.array_equal(start.particles.velocity, last.particles.velocity)


def test_a_hoomd_frame_without_velocities_gets_thermal_ones(tmp_path):
    import gsd.hoomd

    from vrheo.experiment import Experiment

    rng = np.random.default_rng(0)
    fr = gsd.hoomd.Frame()
    fr.configuration.box = [3.2, 3.2, 1.0, 0, 0, 0]
    fr.configuration.dimensions = 2
    # a jittered 14 x 14 lattice: another N than the config's 16 x 16
    side = (np.arange(14) + 0.5) * 3.2 / 14 - 1.6
    xy = np.stack(np.meshgrid(side, side), -1).reshape(-1, 2)
    fr.particles.N = 196
    pos = np.zeros((196, 3), dtype=np.float32)
    pos[:, :2] = xy + rng.uniform(-0.01, 0.01, xy.shape)
    fr.particles.position = pos
    fr.particles.types = ["A"]
    path = tmp_path / "hoomd.gsd"
    with gsd.hoomd.open(str(path), "w") as t:
        t.append(fr)
    exp = Experiment.from_parts(
        geometry={"dim": 2, "l": [3.2], "dx": 0.2},
        run={"steps": 5, "threads": 1, "initial_state": str(path)},
    )
    st = exp.sim.state
    assert st.n == 196 and st.mass[0] == pytest.approx(3.2**2 / 196)
    assert np.allclose(np.sort(st.pos[:, 0]), np.sort(pos[:, 0] + 1.6), atol=1e-6)
    assert 0.5 < st.vel[:, :2].var() * st.mass[0] < 1.5  # kT = 1
    exp.run_to()


@pytest.mark.parametrize(
    "extra, key",
    [
        ('initial_state = "missing.gsd"', "run.initial_state"),
        ('initial_state = "frame.gsd"\ninitial_frame = 5', "run.initial_frame"),
    ],
)
def test_bad_initial_states_are_refused_naming_the_key(tmp_path, extra, key):
    import gsd.hoomd

    fr = gsd.hoomd.Frame()
    fr.configuration.box = [3.2, 3.2, 1.0, 0, 0, 0]
    fr.configuration.dimensions = 2
    fr.particles.N = 1
    fr.particles.position = np.zeros((1, 3), dtype=np.float32)
    with gsd.hoomd.open(str(tmp_path / "frame.gsd"), "w") as t:
        t.append(fr)
    f = write(tmp_path, SMALL.format(steps=10, ckpt=0, traj=0)
              .replace("[run]\n", f"[run]\n{extra}\n"))  # fmt: skip
    r = vrheo("run", str(f), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert r.returncode == 2 and key in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
    # a box that is not the config's
    g = write(tmp_path, SMALL.replace("l = 3.2", "l = 4.0").format(
        steps=10, ckpt=0, traj=0).replace(
        "[run]\n", '[run]\ninitial_state = "frame.gsd"\n'), "box.toml")  # fmt: skip
    r = vrheo("check", str(g), cwd=tmp_path)
    assert r.returncode == 2 and "config's box" in r.stderr


# -- sweeps as batch jobs (dask-jobqueue) ------------------------------------------
@pytest.mark.parametrize("system, marker", [("slurm", "#SBATCH"), ("pbs", "#PBS")])
def test_sweep_renders_the_batch_job_script(tmp_path, system, marker):
    pytest.importorskip("dask_jobqueue")
    f = write(tmp_path, SMALL.format(steps=60, ckpt=0, traj=0)
              + '[sweep]\n"fluid.eta" = [2.0, 4.0]\n', "sweep.toml")  # fmt: skip
    r = vrheo("sweep", str(f), "--batch", system, "--batch-option", "queue=short",
              "--batch-option", "walltime=00:30:00", "--print-job-script",
              cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert marker in r.stdout and "short" in r.stdout and "00:30:00" in r.stdout
    assert "export NUMBA_NUM_THREADS=1" in r.stdout  # single-threaded members
    assert not (tmp_path / "runs").exists()  # nothing submitted, nothing written
    bad = vrheo("sweep", str(f), "--batch", system, "--batch-option", "nonsense",
                "--print-job-script", cwd=tmp_path)  # fmt: skip
    assert bad.returncode == 2 and "--batch-option" in bad.stderr


def test_sweep_members_run_as_jobs_on_the_local_stand_in(tmp_path):
    f = write(tmp_path, SMALL.format(steps=60, ckpt=0, traj=0)
              + '[sweep]\n"fluid.eta" = [2.0, 4.0]\n', "sweep.toml")  # fmt: skip
    out = tmp_path / "sw"
    r = vrheo("sweep", str(f), "--out", str(out), "--batch", "local", "--jobs", "2",
              cwd=tmp_path, timeout=170)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "local cluster: 2 job(s)" in r.stdout
    summary = json.loads((out / "sweep_results.json").read_text())
    assert [row["status"] for row in summary["table"]] == ["finished"] * 2


def test_profiles_open_in_xarray_with_dimensions_units_and_errors(tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    text = (
        "[geometry]\ndim = 2\nl = 3.2\nl_bc = 1.6\nl_0 = 0.8\ndx = 0.2\n"
        '[flow]\npreset = "simple_shear"\ngamma_dot = 1.0\n'
        "[run]\nsteps = 600\nseed = 2\n"
        "[measurement]\nequilibration = 100\nsample_every = 5\nbins = 4\n"
    )
    f = write(tmp_path, text)
    out = tmp_path / "run"
    assert vrheo("run", str(f), "--out", str(out), cwd=tmp_path).returncode == 0
    ds = xr.open_dataset(out / "profiles.h5", engine="h5netcdf")
    assert ds["velocity"].dims == ("y", "component")
    assert ds["stress"].dims == ("y", "part", "component", "component_j")
    assert ds["velocity"].attrs["units"] == "length/time"
    assert ds["stress_total"].attrs["units"] == "force/length"
    assert ds["mass_density"].attrs["units"] == "mass/length^2"
    assert np.allclose(ds["y"], ds["bin_centres"]) and ds.sizes["edge"] == 5
    assert "kinetic" in ds["part"].attrs["labels"]
    for name in ("number_density", "mass_density", "kT"):
        assert np.all(ds[f"{name}_error"].values > 0), name
    assert np.all(ds["velocity_error"].values[:, :2] > 0)
    assert np.all(ds["stress_total_error"].values[:, :2, :2] > 0)
    # the slab errors are those of the region stress, sqrt(bins) larger
    res = json.loads((out / "results.json").read_text())["results"]
    slab = float(ds["stress_total_error"].values[:, 0, 1].mean()) / np.sqrt(4)
    assert 0.4 < slab / res["sigma_xy"]["error"] < 2.5


# -- Ctrl-C: exit 130, and the folder continues -------------------------------------
def _interrupt_when(proc, ready, timeout=120):
    """SIGINT ``proc`` once ``ready()`` holds (and half a second more, so the
    signal lands in the stepping loop); its exit code and stderr."""
    import signal
    import time

    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None and not ready():
        time.sleep(0.2)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def _start(args, cwd):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "vrheo.cli.main", *args], cwd=cwd, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_swallowed_ctrl_c_is_raised_again_at_the_next_progress_report():
    """CPython drops a KeyboardInterrupt raised inside a weakref callback
    ("Exception ignored"); the latch remembers it and the progress callback
    raises it again, so the run stops instead of going on to its end."""
    import gc
    import signal
    import weakref

    from vrheo.cli.console import NoProgress
    from vrheo.cli.interrupt import LatchedProgress, SigintLatch

    class Thing:
        pass

    def callback(_ref):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):  # bytecode, where the handler runs
            pass

    previous = signal.getsignal(signal.SIGINT)
    with SigintLatch() as latch:
        prog = LatchedProgress(NoProgress(), latch)
        prog(None)  # nothing seen yet: no interrupt
        thing = Thing()
        ref = weakref.ref(thing, callback)
        del thing  # the callback runs; its KeyboardInterrupt is swallowed
        gc.collect()
        assert ref() is None and latch.seen
        with pytest.raises(KeyboardInterrupt):
            prog(None)
    assert signal.getsignal(signal.SIGINT) is previous


def test_ctrl_c_exits_130_and_the_run_resumes(tmp_path):
    # long enough that the signal comes while it runs (the rest is resumed)
    f = write(tmp_path, SMALL.format(steps=12000, ckpt=100, traj=0))
    out = tmp_path / "run"
    proc = _start(["run", str(f), "--out", str(out)], tmp_path)
    code, err = _interrupt_when(proc, lambda: any((out / "checkpoints").glob("*.npz")))
    assert code == 130, err
    assert "vrheo resume" in err
    r = vrheo("resume", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "finished" and man["resumed_at_steps"][0] > 0


def test_ctrl_c_exits_130_during_a_sweep_and_it_continues(tmp_path):
    f = write(tmp_path, SMALL.format(steps=12000, ckpt=100, traj=0)
              + '[sweep]\n"fluid.eta" = [2.0]\n', "sweep.toml")  # fmt: skip
    out = tmp_path / "sw"
    proc = _start(["sweep", str(f), "--out", str(out), "--workers", "1"], tmp_path)
    code, err = _interrupt_when(
        proc, lambda: any((out / "members").glob("*/checkpoints/*.npz"))
    )
    assert code == 130, err
    assert "to continue" in err
    r = vrheo("sweep", str(f), "--out", str(out), "--workers", "1", cwd=tmp_path,
              timeout=170)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((out / "sweep_results.json").read_text())
    assert summary["table"][0]["status"] == "finished"
    man = json.loads((out / "members" / "eta=2_r0" / "manifest.json").read_text())
    assert man["resumed_at_steps"]  # continued from its checkpoint


def test_quiet_and_verbose(tmp_path):
    """--quiet prints nothing but warnings and errors; --verbose adds the
    derived quantities and a line per checkpoint; both before or after the
    subcommand."""
    f = write(tmp_path, SMALL.format(steps=100, ckpt=50, traj=0))
    assert vrheo("check", str(f), "--quiet", cwd=tmp_path).stdout == ""
    quiet = vrheo("run", str(f), "--out", str(tmp_path / "q"), "-q", cwd=tmp_path)
    assert quiet.returncode == 0, quiet.stderr
    assert quiet.stdout == ""
    loud = vrheo("--verbose", "run", str(f), "--out", str(tmp_path / "v"), cwd=tmp_path)
    assert loud.returncode == 0, loud.stderr
    assert "derived quantities of this run" in loud.stdout
    assert "checkpoint at step 50" in loud.stdout
    assert "run folder:" in loud.stdout and "performance:" in loud.stdout

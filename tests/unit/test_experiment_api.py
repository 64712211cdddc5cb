"""The experiment layer from Python: section objects, the one time step, the
operation order, and the run folder of an experiment built without a file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.golden.fingerprint import EXAMPLES, GOLDEN, environment, folder_fingerprint
from vrheo.errors import VrheoError
from vrheo.experiment import Experiment, RunFolderError, derive, start_run
from vrheo.io.config import load_experiment
from vrheo.io.schema import (
    FlowConfig,
    FluidConfig,
    GeometryConfig,
    MeasurementConfig,
    OutputConfig,
    RunConfig,
)
from vrheo.operations import Trigger


def _shear_parts(steps: int = 30) -> dict:
    """examples/simple_shear.toml as Python section objects."""
    return {
        "name": "simple_shear",
        "description": "Simple shear, gamma_dot = 1, arbitrary-flow boundary condition",
        "fluid": FluidConfig(rho0=1.0, c=80.0, eta=3.0, kT=1.0, h_over_dx=4.0),
        "geometry": GeometryConfig(dim=2, l=[4.8], l_bc=1.6, l_0=1.6, dx=0.2),
        "flow": FlowConfig(preset="simple_shear", gamma_dot=1.0, N_u=10),
        "run": RunConfig(steps=steps, dt="auto", seed=1, checkpoint_every=2000),
        "measurement": MeasurementConfig(equilibration=15, sample_every=10, bins=6),
        "output": OutputConfig(trajectory_every=2000),
    }


def test_derived_dt_is_the_run_dt():
    for name in ("simple_shear", "planar_extension", "equilibrium"):
        cfg = load_experiment(EXAMPLES / f"{name}.toml")
        exp = Experiment(cfg)
        assert exp.sim.dt == derive(cfg).dt == exp.derived.dt


def test_experiment_from_parts_gives_the_file_run(tmp_path, capsys):
    """Built from Python objects, the Quickstart experiment writes the same
    run folder as its TOML file (golden fingerprint of 30 steps)."""
    doc = json.loads(GOLDEN.read_text())
    if environment() != doc["environment"]:
        pytest.skip("golden values recorded with other library versions")
    exp = Experiment.from_parts(**_shear_parts())
    start_run(exp, tmp_path / "run")
    capsys.readouterr()
    assert folder_fingerprint(tmp_path / "run") == doc["examples"]["simple_shear"]
    table = exp.results_table()
    assert table.loc["eta_s_over_eta", "unit"] == "1"
    assert np.isfinite(table.loc["eta_s_over_eta", "value"])


def test_from_parts_refuses_bad_keys_like_a_file():
    from vrheo.io.config import ConfigProblems

    parts = _shear_parts()
    parts["flow"] = {"preset": "simple_shear", "gamma_dot": 0.0}
    with pytest.raises(ConfigProblems) as err:
        Experiment.from_parts(**parts)
    assert "flow.gamma_dot" in str(err.value)


def test_run_folder_refuses_an_experiment_that_has_run(tmp_path):
    exp = Experiment.from_parts(**_shear_parts())
    exp.run_to(2)
    with pytest.raises(RunFolderError, match="already run 2 steps"):
        start_run(exp, tmp_path / "run")
    assert not (tmp_path / "run").exists()
    assert issubclass(RunFolderError, VrheoError)


class _Probe:
    def __init__(self, log: list, name: str, category: str | None, period=1):
        self.log, self.name, self.period = log, name, period
        if category is not None:
            self.category = category

    def __call__(self, sim) -> None:
        self.log.append((sim.step, self.name))


def test_operations_run_by_category_not_by_insertion(fluid_sim_factory):
    sim = fluid_sim_factory(edge=2.0)
    log: list = []
    for name, cat in [
        ("writer", "writer"),
        ("updater", "updater"),
        ("default", None),
        ("sampler", "sampler"),
        ("constraint", "constraint"),
    ]:
        sim.add(_Probe(log, name, cat))
    sim.run(1)
    assert [n for _, n in log] == [
        "constraint",
        "sampler",
        "updater",
        "default",
        "writer",
    ]


def test_trigger_period_and_phase(fluid_sim_factory):
    sim = fluid_sim_factory(edge=2.0)
    log: list = []
    sim.add(_Probe(log, "p", "sampler"), trigger=Trigger(3, phase=1))
    sim.run(8)
    assert [s for s, _ in log] == [1, 4, 7]
    with pytest.raises(VrheoError, match="phase"):
        Trigger(3, phase=3)


def test_remove_takes_an_operation_out_of_the_loop(fluid_sim_factory):
    sim = fluid_sim_factory(edge=2.0)
    log: list = []
    probe = _Probe(log, "p", "sampler")
    sim.add(probe)
    sim.run(2)
    sim.remove(probe)
    sim.run(2)
    assert [s for s, _ in log] == [1, 2]
    assert sim.operations == ()
    with pytest.raises(VrheoError, match="an operation added"):
        sim.remove(probe)
    with pytest.raises(AttributeError):
        sim.operations.append(probe)  # read-only: use add and remove


def test_progress_estimate_is_recomputed_at_a_bounded_share_of_the_run(monkeypatch):
    """The progress line's headline estimate is recomputed only when the
    time since the last one is ``ESTIMATE_SPACING`` times its cost (its
    statistics grow with the series), and once more at the end."""
    import time

    from vrheo.experiment import core
    from vrheo.io.config import validate_experiment

    cfg = validate_experiment(
        {
            "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
            "run": {"steps": 400, "seed": 5},
            "measurement": {"equilibration": 20, "sample_every": 10, "bins": 4},
        }
    )
    exp = core.Experiment(cfg)
    calls = []

    def slow_estimate():
        calls.append(exp.step)
        time.sleep(0.02)
        return ("eta", 1.0, 0.1)

    monkeypatch.setattr(exp, "main_estimate", slow_estimate)
    reports = []
    t0 = time.perf_counter()
    exp.run_to(400, progress=reports.append, progress_interval=0.0)
    wall = time.perf_counter() - t0
    assert len(reports) > 10 and all(r.estimate == ("eta", 1.0, 0.1) for r in reports)
    # at most one estimate per ESTIMATE_SPACING x 0.02 s, plus the first and last
    assert len(calls) <= wall / (core.ESTIMATE_SPACING * 0.02) + 2
    assert calls[-1] == 400

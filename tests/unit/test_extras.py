"""Optional packages and absurd magnitudes: refused at check time, naming the
key, before anything is written."""

from __future__ import annotations

import logging

import pytest

import vrheo.experiment.rundir as rundir
import vrheo.extras as extras
from vrheo.extras import MissingPackage, install_hint, require
from vrheo.io.config import ConfigProblems, validate_experiment
from vrheo.io.limits import MAX_MAGNITUDE


def base(**sections) -> dict:
    d = {
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "run": {"steps": 40, "seed": 1},
        "measurement": {"equilibration": 10, "sample_every": 5, "bins": 2},
    }
    for k, v in sections.items():
        d[k] = {**d.get(k, {}), **v}
    return d


def problems(d: dict) -> list[str]:
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(d)
    return [str(p) for p in exc.value.problems]


@pytest.fixture
def without(monkeypatch):
    """Make the named optional modules look uninstalled."""

    def hide(*modules: str) -> None:
        real = extras.available

        def fake(module: str) -> bool:
            return module not in modules and real(module)

        monkeypatch.setattr(extras, "available", fake)
        monkeypatch.setattr(rundir, "available", fake)

    return hide


def test_require_names_the_purpose_and_the_extra():
    with pytest.raises(MissingPackage, match=r"vrheo\[all\]") as exc:
        require("h5py_not_a_module", "profiles.h5")
    assert "profiles.h5 needs h5py_not_a_module" in str(exc.value)
    assert install_hint("gsd") == "pip install 'vrheo[gsd]'"
    assert require("math", "x").sqrt(4.0) == 2.0


def test_requested_outputs_refused_without_their_package(without):
    without("gsd", "pint", "h5py", "matplotlib")
    got = problems(
        base(
            output={"trajectory_every": 10, "profiles": True},
            units={"length": "1 um", "mass": "1 pg", "energy": "4.1e-21 J"},
        )
    )
    joined = "\n".join(got)
    assert "output.trajectory_every = 10: needs gsd" in joined
    assert "vrheo[gsd]" in joined and "vrheo[units]" in joined
    assert "output.profiles = true: needs h5py" in joined
    assert "output.report" not in joined  # default: skipped, not refused


def test_default_outputs_skipped_with_a_note(without, tmp_path, caplog):
    without("h5py", "matplotlib")
    cfg = validate_experiment(base())
    with caplog.at_level(logging.WARNING, logger="vrheo"):
        rundir.start_run(cfg, tmp_path / "run")
    assert (tmp_path / "run" / "results.json").exists()
    assert not (tmp_path / "run" / "profiles.h5").exists()
    assert not (tmp_path / "run" / "report.html").exists()
    notes = [r.getMessage() for r in caplog.records]
    assert any("profiles.h5 not written: h5py" in m for m in notes)
    assert any("report.html not written: matplotlib" in m for m in notes)


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [
        ("fluid", "rho0", 1e308),
        ("fluid", "c", 1e308),
        ("fluid", "eta", 1e13),
        ("fluid", "kT", float("inf")),
        ("fluid", "h", 1e308),
        ("flow", "gamma_dot", 1e308),
    ],
)
def test_overflowing_values_refused_naming_the_key(section, key, value, recwarn):
    got = problems(base(**{section: {key: value}}))
    allowed = f"a finite number of magnitude <= {MAX_MAGNITUDE:.0e} (reduced units)"
    assert any(g.startswith(f"{section}.{key} = ") and g.endswith(allowed) for g in got)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_overflowing_box_edge_refused(recwarn):
    got = problems(base(geometry={"l": [1e308, 3.2]}))
    assert any(g.startswith("geometry.l[0] = 1e+308: a finite number") for g in got)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_box_of_too_many_particles_refused_before_building_it():
    got = problems(base(geometry={"l": 9e11}))
    assert any(g.startswith("geometry.l = 9") and "at most 2.1e+09" in g for g in got)

"""Walls in experiment files: schema, errors naming the key, a short run."""

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vrheo.experiment import Experiment
from vrheo.io.config import ConfigProblems, validate_experiment

ROOT = Path(__file__).resolve().parents[2]


def wall_file():
    data = tomllib.loads((ROOT / "examples" / "flow_against_wall.toml").read_text())
    data["geometry"]["wall_equilibration"] = 20
    data["run"]["steps"] = 30
    data["measurement"]["equilibration"] = 10
    return data


def test_wall_tables_validate():
    cfg = validate_experiment(wall_file(), ROOT / "examples")
    (w,) = cfg.geometry.walls
    assert (w.kind, w.axis, w.lo, w.hi) == ("slab", "y", [2.0], [3.2])


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda w: w.update(kind="sphere"), "kind"),
        (lambda w: w.update(hi=[1.0]), "walls"),
        (lambda w: w.update(colour="red"), "colour"),
        (lambda w: w.update(velocity="fast"), "velocity"),
    ],
)
def test_bad_wall_tables_name_the_key(edit, key):
    data = copy.deepcopy(wall_file())
    edit(data["geometry"]["walls"][0])
    with pytest.raises(ConfigProblems) as err:
        validate_experiment(data, ROOT / "examples")
    text = "\n".join(err.value.lines())
    assert "geometry.walls" in text and key in text


def test_walls_are_frozen_and_reflect():
    exp = Experiment(validate_experiment(wall_file(), ROOT / "examples"))
    st = exp.sim.state
    assert st.step == 0  # the wall equilibration is not part of the run
    frozen = st.frozen == 1
    y = st.pos[frozen, 1]
    assert frozen.any() and np.all((y >= 2.0) & (y < 3.2))
    exp.run_to(30)
    mob = st.frozen == 0
    assert not np.any((st.pos[mob, 1] >= 2.0) & (st.pos[mob, 1] < 3.2))

"""The paper-reproduction suite: every item's quick variant runs and writes
its table and figure; every base file is a valid experiment file."""

from __future__ import annotations

import json
import math
from importlib import resources

import pytest

from vrheo.io.config import load_experiment
from vrheo.reproduce import ITEMS, run_item


def test_base_files_are_valid_experiments():
    files = resources.files("vrheo.reproduce").joinpath("files")
    names = sorted(f.name for f in files.iterdir() if f.name.endswith(".toml"))
    assert {i.base_file for i in ITEMS.values()} <= set(names)
    for name in names:
        with resources.as_file(files.joinpath(name)) as path:
            load_experiment(path)


@pytest.mark.parametrize("name", sorted(ITEMS))
def test_quick_variant_writes_table_and_figure(name, tmp_path):
    out = tmp_path / name
    res = run_item(name, out, quick=True)
    doc = json.loads((out / "table.json").read_text())
    assert doc["quick"] is True and doc["figure"] == ITEMS[name].figure
    assert len(doc["rows"]) == len(res.rows) >= 3
    assert all(math.isfinite(r["value"]) for r in doc["rows"])
    assert (out / "figure.png").read_bytes()[:4] == b"\x89PNG"
    assert "| quantity | paper | vrheo | note |" in (out / "table.md").read_text()

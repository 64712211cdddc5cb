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
    if name in ("fig4", "fig5", "fig6"):
        # the core-stress PDFs of the paper's panels, one curve per point
        pdfs = [p for p in doc["panels"] if p["ylabel"] == "PDF"]
        assert pdfs and all(len(p["series"]) >= 2 for p in pdfs)


def test_buffer_overhead_definitions():
    """docs/validation.md's N_0/N_core = 3.69 for l = 8h, l_0 = 3.75h; the
    per-axis fraction is the one that spans the paper's 20-50 %."""
    from vrheo.reproduce.fig4 import overhead

    assert overhead(8.0, 3.75)["N0/N_core"] == pytest.approx(3.69, abs=0.005)
    lo, hi = overhead(25.0, 3.75), overhead(4.0, 3.75)
    assert 0.2 <= lo["2l0/L_total"] < hi["2l0/L_total"] <= 0.5
    assert hi["N0/N_total"] > 0.5 and lo["N0/N_core"] > 0.5


def test_droplet_models():
    """Without diffusion the disc deforms as tanh(rate t); the diffusion fit
    recovers D_s from a synthetic gyration history."""
    import numpy as np

    from vrheo.reproduce.extension import affine_diffusive_D, diffusion_fit

    t = np.linspace(0.0, 2.0, 201)
    np.testing.assert_allclose(affine_diffusive_D(t, 0.5, 0.16, 0.0), np.tanh(0.5 * t))
    rate, ds, g0 = 0.5, 0.03, 0.16
    k = ds / rate
    gx = (g0 + k) * np.exp(2 * rate * t) - k
    gy = (g0 - k) * np.exp(-2 * rate * t) + k
    ts = {"time": t, "tracer_a": 2 * np.sqrt(gx), "tracer_b": 2 * np.sqrt(gy)}
    assert diffusion_fit(ts, rate) == pytest.approx(ds, rel=1e-3)
    assert affine_diffusive_D(t, rate, g0, ds)[-1] < np.tanh(rate * t[-1])


def test_fig12_cell_grows_with_the_chains():
    """The long chains run in a larger cell (docs/paper.md, Fig. 12): N = 32
    by Lees-Edwards in a 25.6 box for half the steps, at rest in 12.8."""
    from vrheo.reproduce.fig12 import _point

    def cell(n, m):
        c = _point(n, m, False)
        return c["geometry"]["l"], c["run"]["steps"]

    assert cell(8, "bc") == (8.0, 48000) and cell(8, "le") == (6.4, 48000)
    assert cell(16, "bc") == (16.0, 96000) and cell(16, "rest") == (12.8, 96000)
    assert cell(32, "le") == (25.6, 120000) and cell(32, "rest") == (12.8, 240000)
    assert cell(32, "le")[0] != _point(32, "le", True)["geometry"]["l"]

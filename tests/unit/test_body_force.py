"""[body_force] experiments: their checks, the channel geometry and the fits."""

from __future__ import annotations

import numpy as np
import pytest

from vrheo.io.body_force import body_force_speed, channel_gap, couette_speed
from vrheo.io.config import ConfigProblems, validate_experiment
from vrheo.measure.rheology import poiseuille_viscosity, reverse_poiseuille_viscosity

WALLS = [
    {"kind": "slab", "axis": "y", "lo": [0.0], "hi": [1.2]},
    {"kind": "slab", "axis": "y", "lo": [8.4], "hi": [9.6]},
]


def channel(kind: str = "uniform", walls=WALLS, **over) -> dict:
    d = {
        "geometry": {"dim": 2, "l": [4.8, 9.6], "dx": 0.2, "walls": walls},
        "body_force": {"kind": kind, "g": 0.5},
        "run": {"steps": 40, "seed": 1},
        "measurement": {"equilibration": 10, "profile_axis": "y"},
    }
    for k, v in over.items():
        d[k] = {**d.get(k, {}), **v}
    return d


def problems(d: dict) -> list[str]:
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(d)
    return [str(p) for p in exc.value.problems]


def test_channel_gap_and_speed():
    cfg = validate_experiment(channel())
    assert channel_gap(cfg) == (1.2, 8.4)
    assert body_force_speed(cfg) == pytest.approx(0.5 * 7.2**2 / (8 * 3.0))
    below = {"kind": "half_space", "axis": "y", "position": 1.0}
    half = [below, {**below, "position": 9.0, "side": "above"}]
    assert channel_gap(validate_experiment(channel(walls=half))) == (1.0, 9.0)
    # one wall at the box edge: its periodic image bounds the channel
    assert channel_gap(validate_experiment(channel(walls=WALLS[:1]))) == (1.2, 9.6)
    rp = validate_experiment(channel("reverse_poiseuille", walls=[]))
    assert body_force_speed(rp) == pytest.approx(0.5 * 9.6**2 / (32 * 3.0))


@pytest.mark.parametrize(
    ("over", "key"),
    [
        ({"flow": {"preset": "simple_shear", "gamma_dot": 1.0}}, "body_force.kind"),
        ({"geometry": {"l_bc": 1.6}}, "geometry.l_bc"),
        ({"measurement": {"profile_axis": "x"}}, "measurement.profile_axis"),
        ({}, None),
    ],
)
def test_bad_set_ups_name_the_key(over, key):
    d = channel(**over)
    if key is None:  # one wall inside the box: the gap wraps around the period
        d["geometry"]["walls"] = [{**WALLS[0], "lo": [4.0], "hi": [5.2]}]
        key = "geometry.walls"
    assert any(p.startswith(key) for p in problems(d)), problems(d)


def test_walls_needed_for_uniform_and_refused_for_reverse():
    assert any(p.startswith("geometry.walls") for p in problems(channel(walls=[])))
    got = problems(channel("reverse_poiseuille"))
    assert any("none for body_force.kind" in p for p in got)


def test_parabola_fit_recovers_eta_and_its_error(rng):
    eta, g, rho = 3.0, 0.5, 1.0
    y = np.linspace(1.6, 8.0, 16)
    exact = rho * g * (y - 1.2) * (8.4 - y) / (2 * eta) + 0.05  # with a slip
    fits = []
    for _ in range(200):  # the error bar covers the scatter of the estimate
        blocks = exact + rng.normal(0, 0.05, (16, y.size))
        fits.append(poiseuille_viscosity(y, blocks, g, rho)[0])
    means = np.array([f.mean for f in fits])
    assert abs(means.mean() - eta) < 3 * means.std() / np.sqrt(len(means))
    assert np.mean([f.sem for f in fits]) == pytest.approx(means.std(), rel=0.2)


def test_reverse_fit_on_block_profiles(rng):
    eta, g, rho, L = 3.0, 1.0, 1.0, 9.6
    edges = np.linspace(0.0, L, 25)
    from vrheo.flow.poiseuille import reverse_poiseuille_shape_bin_average

    v = rho * g / (2 * eta) * reverse_poiseuille_shape_bin_average(edges, L) + 0.1
    blocks = v + rng.normal(0, 0.02, (16, v.size))
    fit, _ = reverse_poiseuille_viscosity(edges, blocks, L, g, rho, blocks=True)
    assert abs(fit.mean - eta) < 4 * fit.sem < 0.1


def test_walls_moving_apart_along_x_make_a_couette_experiment():
    moving = [WALLS[0], {**WALLS[1], "velocity": [4.0, 0.0, 0.0]}]
    d = channel(walls=moving)
    del d["body_force"]
    assert couette_speed(validate_experiment(d)) == 4.0
    d["geometry"]["walls"] = WALLS  # both at rest: no Couette flow
    assert couette_speed(validate_experiment(d)) is None

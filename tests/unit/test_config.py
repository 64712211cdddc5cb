"""Experiment-file schema: validation messages, cross-checks, warnings, sweeps."""

from __future__ import annotations

import numpy as np
import pytest

from vrheo.io.config import (
    ConfigProblems,
    ExperimentConfig,
    load_experiment,
    physics_warnings,
    validate_experiment,
)
from vrheo.io.sweep_config import dumps_toml, load_sweep


def base(**sections) -> dict:
    """A small valid experiment mapping, sections overridden."""
    d = {
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "run": {"steps": 100, "seed": 1},
    }
    for k, v in sections.items():
        d[k] = {**d.get(k, {}), **v}
    return d


def problems(d: dict) -> list[str]:
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(d)
    return [str(p) for p in exc.value.problems]


def test_defaults_are_the_paper_fluid():
    cfg = validate_experiment(base())
    assert cfg.fluid.rho0 == 1.0 and cfg.fluid.eta == 3.0 and cfg.fluid.c == 80.0
    assert cfg.h == pytest.approx(0.8)
    assert cfg.mass == pytest.approx(0.04)
    np.testing.assert_allclose(cfg.box_lengths, [3.2, 3.2])


def test_every_field_is_documented():
    def walk(model):
        for name, f in model.model_fields.items():
            assert f.description, f"{model.__name__}.{name} has no description"
            ann = f.annotation
            if isinstance(ann, type) and hasattr(ann, "model_fields"):
                walk(ann)

    walk(ExperimentConfig)


def test_unknown_key_names_key_and_lists_allowed():
    lines = problems(base(fluid={"etaa": 3.0}))
    assert len(lines) == 1
    assert lines[0].startswith("fluid.etaa = 3.0: unknown key")
    assert "eta" in lines[0] and "rho0" in lines[0]


def test_unknown_section():
    lines = problems({**base(), "fluids": {}})
    assert lines[0].startswith("fluids")


def test_wrong_type_is_not_coerced():
    lines = problems(base(fluid={"c": "80"}))
    assert lines == ['fluid.c = "80": Input should be a valid number']


@pytest.mark.parametrize("eta", [0.0, -3.0])
def test_viscosity_must_be_positive(eta):
    (line,) = problems(base(fluid={"eta": eta}))
    assert line.startswith(f"fluid.eta = {eta}") and "greater than 0" in line


def test_one_line_per_problem_all_reported():
    lines = problems(base(fluid={"eta": -1.0, "kT": -1.0}, run={"seed": -2}))
    keys = sorted(line.split(" ")[0] for line in lines)
    assert keys == ["fluid.eta", "fluid.kT", "run.seed"]


def test_dx_not_below_h():
    (line,) = problems(base(fluid={"h": 0.2}))
    assert line.startswith("geometry.dx = 0.2") and "kernel support h" in line
    (line,) = problems(base(fluid={"h_over_dx": 1.0}))
    assert line.startswith("fluid.h_over_dx = 1.0")


def test_negative_l_bc():
    (line,) = problems(base(geometry={"l_bc": -0.5}))
    assert line.startswith("geometry.l_bc = -0.5")


def test_box_smaller_than_one_cell():
    (line,) = problems(base(geometry={"l": 1.0}))
    assert line.startswith("geometry.l = 1.0") and "kernel cell" in line


def test_per_axis_core_length():
    cfg = validate_experiment(base(geometry={"l": [3.2, 4.0]}))
    np.testing.assert_allclose(cfg.box_lengths, [3.2, 4.0])
    (line,) = problems(base(geometry={"l": [3.2, 4.0, 5.0]}))
    assert line.startswith("geometry.l =")


def test_steps_xor_time_and_auto_dt():
    (line,) = problems(base(run={"time": 1.0}))
    assert line.startswith("run.steps")
    cfg = validate_experiment({**base(), "run": {"time": 0.08}})
    assert cfg.n_steps(8e-4) == 100
    (line,) = problems(base(run={"dt": "fast"}))
    assert line.startswith('run.dt = "fast"')


def test_dt_above_stability_is_refused_unless_forced():
    (line,) = problems(base(run={"dt": 0.01}))
    assert line.startswith("run.dt = 0.01") and "stability limit" in line
    cfg = validate_experiment(base(run={"dt": 0.01, "force_dt": True}))
    assert any("stability limit" in w for w in physics_warnings(cfg))


def test_flow_presets_and_their_checks():
    cfg = validate_experiment(
        base(geometry={"l_bc": 1.6}, flow={"preset": "simple_shear", "gamma_dot": 2.0})
    )
    np.testing.assert_allclose(cfg.gradient_tensor(), [[0, 2], [0, 0]])
    (line,) = problems(base(flow={"preset": "simple_shear", "gamma_dot": 1.0}))
    assert line.startswith("geometry.l_bc")
    (line,) = problems(
        base(
            geometry={"l_bc": 1.6},
            flow={"preset": "uniaxial_extension", "epsilon_dot": 1.0},
        )
    )
    assert line.startswith('flow.preset = "uniaxial_extension"')
    cfg3 = validate_experiment(
        base(
            geometry={"dim": 3, "l": 1.6, "l_bc": 1.6},
            flow={"preset": "uniaxial_extension", "epsilon_dot": 1.0},
        )
    )
    np.testing.assert_allclose(np.diag(cfg3.gradient_tensor()), [1, -0.5, -0.5])


def test_dubious_settings_warn_with_reason():
    cfg = validate_experiment(
        base(
            geometry={"l_bc": 1.0, "l_0": 1.0},
            flow={"preset": "planar_extension", "epsilon_dot": 4.0},
            run={"dt": 0.0012},
        )
    )
    w = " | ".join(physics_warnings(cfg))
    assert "Mach number" in w and "l_bc = 1 < 2h" in w and "l_0 = 1 < 3.75h" in w
    assert "stability limit" in w
    quiet = validate_experiment(
        base(
            geometry={"l_bc": 1.6, "l_0": 3.0},
            flow={"preset": "planar_extension", "epsilon_dot": 0.5},
        )
    )
    assert physics_warnings(quiet) == []
    hot = validate_experiment(base(fluid={"kT": 400.0}))
    (line,) = [x for x in physics_warnings(hot) if x.startswith("thermal speed")]
    assert "sqrt(kT/m) = 100 is 1.2 of c = 80" in line


def test_field_file_unreadable_and_wrong_shape(tmp_path):
    d = base(geometry={"l_bc": 1.6}, flow={"field_file": "missing.npy"})
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(d, tmp_path)
    assert str(exc.value.problems[0]).startswith("flow.field_file")
    np.save(tmp_path / "bad.npy", np.zeros((4, 4, 3, 2)))
    d["flow"]["field_file"] = "bad.npy"
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(d, tmp_path)
    (p,) = exc.value.problems
    assert p.key == "flow.field_file" and "(4, 4, 3, 2)" in p.allowed
    np.save(tmp_path / "good.npy", np.zeros((5, 5, 2)))
    d["flow"]["field_file"] = "good.npy"
    cfg = validate_experiment(d, tmp_path)
    assert cfg.flow.field_file == str(tmp_path / "good.npy")


def test_toml_yaml_roundtrip(tmp_path):
    import tomllib

    cfg = validate_experiment(base(output={"trajectory_every": 5}))
    text = dumps_toml(cfg)
    again = validate_experiment(tomllib.loads(text))
    assert again == cfg
    (tmp_path / "e.yaml").write_text(
        "geometry: {dim: 2, l: 3.2, dx: 0.2}\nrun: {steps: 10}\n"
    )
    assert load_experiment(tmp_path / "e.yaml").run.steps == 10
    (tmp_path / "bad.toml").write_text("[geometry\n")
    with pytest.raises(ConfigProblems) as exc:
        load_experiment(tmp_path / "bad.toml")
    assert "TOML" in str(exc.value) or "toml" in str(exc.value)


def test_sweep_grid_and_replicas(tmp_path):
    (tmp_path / "s.toml").write_text(
        "[geometry]\ndim = 2\nl = 3.2\nl_bc = 1.6\ndx = 0.2\n"
        '[flow]\npreset = "simple_shear"\ngamma_dot = 1.0\n'
        "[run]\nsteps = 10\nseed = 7\n"
        '[sweep]\nreplicas = 2\n"flow.gamma_dot" = [0.5, 2.0]\n'
    )
    spec, members = load_sweep(tmp_path / "s.toml")
    assert len(members) == 4 and spec["axes"] == {"flow.gamma_dot": [0.5, 2.0]}
    seeds = sorted((m.config.flow.gamma_dot, m.config.run.seed) for m in members)
    assert seeds == [(0.5, 7), (0.5, 8), (2.0, 7), (2.0, 8)]
    assert len({m.name for m in members}) == 4
    (tmp_path / "b.toml").write_text(
        "[geometry]\ndim = 2\nl = 3.2\ndx = 0.2\n[run]\nsteps = 10\n"
        '[sweep]\n"fluid.eta" = [1.0, -1.0]\n'
    )
    with pytest.raises(ConfigProblems) as exc:
        load_sweep(tmp_path / "b.toml")
    assert str(exc.value.problems[0]).startswith("fluid.eta = -1.0")


def test_units_table_checked_and_converted():
    from vrheo.io.outputs import UnitConverter

    units = {"length": "1 um", "mass": "1e-15 kg", "energy": "4.11e-21 J"}
    cfg = validate_experiment({**base(), "units": units})
    assert cfg.units.length == "1 um"
    (line,) = problems({**base(), "units": {**units, "energy": "3 m"}})
    assert line.startswith('units.energy = "3 m"')
    (line,) = problems({**base(), "units": {**units, "time": "1 s"}})
    assert line.startswith("units.energy") and "exactly one" in line
    conv = UnitConverter(units, dim=3)
    # time unit = L sqrt(M/E): 1e-6 m * sqrt(1e-15/4.11e-21) s
    t0 = 1e-6 * (1e-15 / 4.11e-21) ** 0.5
    eta = conv.convert(3.0, 0.1, "mass/(length time)")
    assert eta["unit"] == "Pa*s"
    assert eta["value"] == pytest.approx(3.0 * 1e-15 / (1e-6 * t0))
    rate = conv.convert(2.0, 0.0, "1/time")
    assert rate["unit"] == "1/s" and rate["value"] == pytest.approx(2.0 / t0)
    stress2d = UnitConverter(units, dim=2).convert(1.0, 0.0, "force/length")
    assert stress2d["unit"] == "N/m"
    assert stress2d["value"] == pytest.approx(4.11e-21 / 1e-12)
    assert conv.convert(1.0, 0.0, "1") == {"value": 1.0, "error": 0.0, "unit": ""}


def test_nodal_velocities_checked():
    good = [[-2.0, 2.0], [-2.0, -2.0], [2.0, 2.0], [2.0, -2.0]]
    cfg = validate_experiment(
        base(geometry={"l_bc": 1.6}, flow={"nodal_velocities": good})
    )
    assert cfg.max_flow_speed() == pytest.approx(8**0.5)
    (line,) = problems(
        base(geometry={"l_bc": 1.6}, flow={"nodal_velocities": good[:3]})
    )
    assert line.startswith("flow.nodal_velocities") and "4 corner" in line
    (line,) = problems(base(flow={"nodal_velocities": good}))
    assert line.startswith("geometry.l_bc")


def test_tracer_droplet_deforms_in_planar_extension():
    """A material circle at the stagnation point: a grows, b shrinks, D > 0."""
    from vrheo.experiment import Experiment

    cfg = validate_experiment(
        base(
            geometry={"l": 1.6, "l_bc": 1.6, "l_0": 0.8},
            flow={"preset": "planar_extension", "epsilon_dot": 2.0},
            run={"steps": 300, "seed": 2},
            measurement={"tracer_radius": 0.7, "sample_every": 10, "equilibration": 0},
        )
    )
    exp = Experiment(cfg)
    assert (exp.sim.state.typeid == 1).sum() > 20
    exp.run_to()
    s = exp.recorder.series()
    assert s["tracer_a"][0] == pytest.approx(0.7, rel=0.15)
    assert s["tracer_a"][-1] > 1.3 * s["tracer_a"][0]
    assert s["tracer_D"][-1] > 0.2
    assert abs(s["tracer_angle"][-1]) < 0.3  # stretched along x

"""FENE chains in experiment files ([fluid.chains]): schema, CLI, results, report.

Tiny systems (256 particles, a few dozen steps), single-threaded.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from vrheo.cli.main import main
from vrheo.io.config import ChainsConfig, ConfigProblems, validate_experiment

from .test_cli import CHROMIUM, PROBE, _chromium_image_count, vrheo

TINY = """\
name = "tiny_melt"
[fluid.chains]
{chains}
[geometry]
dim = 2
l = 3.2
dx = 0.2
[flow]
preset = "simple_shear"
gamma_dot = 2.0
method = "lees_edwards"
[run]
steps = {steps}
seed = 4
[measurement]
equilibration = 10
sample_every = 5
bins = 4
[output]
trajectory_every = {traj}
"""


def base(chains: dict, **sections) -> dict:
    d = {
        "fluid": {"chains": chains},
        "geometry": {"dim": 2, "l": 3.2, "dx": 0.2},
        "run": {"steps": 40, "seed": 1},
    }
    d.update(sections)
    return d


def test_chains_table_validates_with_defaults():
    cfg = validate_experiment(base({"N": 4}))
    ch = cfg.fluid.chains
    assert (ch.N, ch.phi_p, ch.k, ch.lambda_max) == (4, 1.0, None, None)
    assert ch.direction == [1.0, 0.0, 0.0]
    for name, f in ChainsConfig.model_fields.items():
        assert f.description, name
    from vrheo.experiment import derive
    from vrheo.polymers import default_fene_parameters

    c = derive(cfg).chains
    k, lam = default_fene_parameters(cfg.h, cfg.fluid.kT)
    assert c["k"] == pytest.approx(k) and c["lambda_max"] == pytest.approx(lam)
    assert (c["n_chains"], c["n_chain_beads"], c["n_solvent"]) == (64, 256, 0)
    sol = derive(validate_experiment(base({"N": 8, "phi_p": 0.25, "k": 10}))).chains
    assert (sol["n_chains"], sol["n_solvent"], sol["n_bonds"]) == (8, 192, 56)
    assert sol["k"] == 10.0


BAD = {
    "N_1": ("N = 1", "fluid.chains.N"),
    "N_not_divisor": ("N = 3", "fluid.chains.N"),
    "phi_zero": ("N = 4\nphi_p = 0.0", "fluid.chains.phi_p"),
    "phi_above_one": ("N = 4\nphi_p = 1.5", "fluid.chains.phi_p"),
    "phi_no_chain": ("N = 8\nphi_p = 0.01", "fluid.chains.phi_p"),
    "negative_k": ("N = 4\nk = -5.0", "fluid.chains.k"),
    "lambda_zero": ("N = 4\nlambda_max = 0.0", "fluid.chains.lambda_max"),
    "lambda_below_dx": ("N = 4\nlambda_max = 0.15", "fluid.chains.lambda_max"),
    "unknown_key": ("N = 4\nlength = 3", "fluid.chains.length"),
    "wrong_type": ('N = "4"', "fluid.chains.N"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_chains_exit_2_name_the_key_write_nothing(tmp_path, case, capsys):
    text, key = BAD[case]
    f = tmp_path / "exp.toml"
    f.write_text(TINY.format(chains=text, steps=20, traj=0))
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out)]) == 2
    errors = [ln for ln in capsys.readouterr().err.splitlines() if "error:" in ln]
    assert len(errors) == 1 and key in errors[0], errors
    assert not out.exists()


def test_chains_refuse_walls_and_tracer():
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(base({"N": 4}, measurement={"tracer_radius": 0.5}))
    assert "measurement.tracer_radius" in str(exc.value)
    wall = {"kind": "slab", "lo": [1.0], "hi": [1.6]}
    geom = {"dim": 2, "l": 3.2, "dx": 0.2, "walls": [wall]}
    with pytest.raises(ConfigProblems) as exc:
        validate_experiment(base({"N": 4}, geometry=geom))
    assert "geometry.walls" in str(exc.value) and "chains" in str(exc.value)


@pytest.mark.browser
def test_chained_run_end_to_end(tmp_path):
    f = tmp_path / "melt.toml"
    f.write_text(TINY.format(chains="N = 4", steps=40, traj=20))
    chk = vrheo("check", str(f), cwd=tmp_path)
    assert chk.returncode == 0, chk.stderr
    assert "64 x N = 4 beads (melt)" in chk.stdout and "192 FENE bonds" in chk.stdout
    out = tmp_path / "run"
    r = vrheo("run", str(f), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads((out / "results.json").read_text())
    R = res["results"]
    for name in ("chain_R2", "chain_Rg2", "chain_theta", "chain_RR_xy", "Psi1"):
        assert np.isfinite(R[name]["value"]) and R[name]["error"] >= 0, name
    # the polymer contribution: bond part, and eta_s less the input eta (3)
    for name in ("eta_bonded", "N1_bonded", "eta_minus_eta_input"):
        assert np.isfinite(R[name]["value"]) and R[name]["error"] >= 0, name
    eta_in = 3.0
    assert R["eta_minus_eta_input"]["value"] == pytest.approx(
        R["eta_s"]["value"] - eta_in
    )
    # chains of 4 beads, bonds ~dx: 0 < Rg^2 < R^2 < (3 lambda_max)^2
    assert 0 < R["chain_Rg2"]["value"] < R["chain_R2"]["value"] < 9 * 1.2**2
    assert 0 <= R["chain_theta"]["value"] <= np.pi / 2
    ch = res["chains"]
    assert (ch["n_chains"], ch["N"], ch["n_bonds"]) == (64, 4, 192)
    bh = ch["bond_length_histogram"]
    # 6 production samples x 192 bonds, all below lambda_max
    assert sum(bh["counts"]) == 6 * 192 and bh["outside"] == 0
    assert sum(ch["theta_histogram"]["counts"]) == 6 * 64
    header = (out / "time_series.csv").read_text().splitlines()[0]
    assert "chain_R2" in header and "chain_theta" in header
    import gsd.hoomd

    with gsd.hoomd.open(str(out / "trajectory.gsd")) as t:
        fr = t[-1]
        assert fr.bonds.N == 192 and "chain" in fr.particles.types
    html = (out / "report.html").read_text()
    assert 'alt="chain orientation and stretch"' in html
    if CHROMIUM is not None:  # the page with the chain figure renders
        probe = tmp_path / "probe.html"
        probe.write_text(html.replace("</body>", PROBE + "</body>"))
        n, broken = _chromium_image_count(probe)
        assert n >= 4 and broken == 0


def test_bond_stress_enters_the_measured_stress():
    # the same chained system with and without the bonded hook of the recorder
    cfg = validate_experiment(
        base(
            {"N": 4},
            run={"steps": 10, "seed": 2},
            measurement={"sample_every": 5, "equilibration": 0, "bins": 2},
        )
    )
    from vrheo.experiment import Experiment
    from vrheo.measure.stress import global_virial_stress

    exp = Experiment(cfg)
    exp.run_to(10)
    sig = exp.recorder.stress_series()[-1]
    parts = global_virial_stress(exp.sim, bonded=exp.bonds.pair_forces)
    from vrheo.measure.stress import PART_BONDED, PART_RANDOM

    assert np.any(parts[PART_BONDED] != 0)
    ref = parts.sum(axis=0) - parts[PART_RANDOM]
    np.testing.assert_allclose(sig[:2, :2], ref[:2, :2], rtol=1e-9, atol=1e-9)
    # the bond part alone is recorded too (the chains' own stress)
    sig_b = exp.recorder.stress_series("bond_")[-1]
    np.testing.assert_allclose(
        sig_b[:2, :2], parts[PART_BONDED, :2, :2], rtol=1e-9, atol=1e-12
    )


def test_sweep_curves_of_chain_statistics_and_report(tmp_path):
    from vrheo.analysis.report import write_report
    from vrheo.experiment.sweep import _curves

    def row(gd, rep, theta, r2):
        e = {"error": 0.1}
        return {
            "member": f"gamma_dot={gd}_r{rep}",
            "status": "finished",
            "overrides": {"flow.gamma_dot": gd},
            "replica": rep,
            "results": {
                "eta_s_over_eta": {"value": 2.0 - 0.01 * gd, **e},
                "N1": {"value": gd**2, **e},
                "Psi1": {"value": 1.0, **e},
                "chain_theta_deg": {"value": theta, **e},
                "chain_R2": {"value": r2, **e},
            },
        }

    spec = {"mode": "grid", "replicas": 2, "axes": {"flow.gamma_dot": [1.0, 3.0]}}
    table = [
        row(1.0, 0, 40.0, 0.3),
        row(1.0, 1, 42.0, 0.31),
        row(3.0, 0, 30.0, 0.4),
        row(3.0, 1, 31.0, 0.41),
    ]
    curves = _curves(spec, table, "eta_s_over_eta")
    assert list(curves) == [
        "eta_s_over_eta",
        "N1",
        "Psi1",
        "chain_theta_deg",
        "chain_R2",
    ]
    th = curves["chain_theta_deg"]
    assert th["x"] == [1.0, 3.0] and th["value"] == pytest.approx([41.0, 30.5])
    assert th["error"][0] == pytest.approx(1.0)  # replica scatter dominates
    summary = {
        **spec,
        "main_quantity": "eta_s_over_eta",
        "table": table,
        "flow_curve": curves["eta_s_over_eta"],
        "curves": curves,
    }
    (tmp_path / "sweep_results.json").write_text(json.dumps(summary))
    html = Path(write_report(tmp_path)).read_text()
    alts = re.findall(r'alt="([^"]+)"', html)
    assert "chain orientation and stretch against rate" in alts
    assert "rheology against the rate" in alts


def test_sweep_curves_keep_other_axes_apart(tmp_path):
    """A grid of rates x chain lengths gives one series per N: members with
    different N are never averaged together (the rates are the x axis)."""
    from vrheo.analysis.report import write_report
    from vrheo.experiment.sweep import _curves, _flow_curve

    def row(eps, N, value):
        return {
            "member": f"eps={eps}_N={N}",
            "status": "finished",
            "overrides": {"flow.epsilon_dot": eps, "fluid.chains.N": N},
            "replica": 0,
            "results": {"eta_E": {"value": value, "error": 0.5}},
        }

    axes = {"flow.epsilon_dot": [0.5, 2.0], "fluid.chains.N": [16, 2, 4]}
    spec = {"mode": "grid", "replicas": 1, "axes": axes}
    table = [
        row(e, N, 10.0 * N + e) for e in axes["flow.epsilon_dot"] for N in (16, 2, 4)
    ]
    c = _flow_curve(spec, table, "eta_E")
    assert c["x_name"] == "flow.epsilon_dot" and "x" not in c
    assert [s["fixed"] for s in c["series"]] == [
        {"fluid.chains.N": 2},
        {"fluid.chains.N": 4},
        {"fluid.chains.N": 16},
    ]
    s4 = c["series"][1]
    assert s4["label"] == "N = 4" and s4["x"] == [0.5, 2.0]
    assert s4["value"] == pytest.approx([40.5, 42.0]) and s4["replicas"] == [1, 1]
    # an axis with a single value is not a series axis
    one = {"mode": "grid", "replicas": 1, "axes": {**axes, "fluid.chains.N": [4]}}
    c1 = _flow_curve(
        one, [r for r in table if r["overrides"]["fluid.chains.N"] == 4], "eta_E"
    )
    assert c1["x"] == [0.5, 2.0] and "series" not in c1
    curves = _curves(spec, table, "eta_E")
    summary = {
        **spec,
        "main_quantity": "eta_E",
        "table": table,
        "flow_curve": c,
        "curves": curves,
    }
    (tmp_path / "sweep_results.json").write_text(json.dumps(summary))
    html = Path(write_report(tmp_path)).read_text()
    assert "flow curve" in re.findall(r'alt="([^"]+)"', html)


def test_polymer_contribution_in_planar_extension():
    """Boundary-driven planar extension of a dimer melt: eta_E less the
    Newtonian 4 eta, and the bond part from the recorded bond stress."""
    from vrheo.experiment import Experiment
    from vrheo.measure.rheology import planar_extensional_viscosity

    cfg = validate_experiment(
        base(
            {"N": 2},
            geometry={"dim": 2, "l": 1.6, "l_bc": 1.6, "l_0": 0.8, "dx": 0.2},
            flow={"preset": "planar_extension", "epsilon_dot": 1.0},
            run={"steps": 30, "seed": 1},
            measurement={"sample_every": 5, "equilibration": 0, "bins": 2},
        )
    )
    exp = Experiment(cfg)
    exp.run_to(30)
    R = exp.results()
    assert R["eta_E_minus_4eta_input"]["value"] == pytest.approx(
        R["eta_E"]["value"] - 4 * 3.0
    )
    bond = planar_extensional_viscosity(exp.recorder.stress_series("bond_"), 1.0)
    assert R["eta_E_bonded"]["value"] == pytest.approx(bond.mean)
    assert bond.mean != 0.0


def _extension(chains, margin, l_core=3.2):
    d = base(
        chains,
        geometry={"dim": 2, "l": l_core, "l_bc": 1.6, "l_0": 3.0, "dx": 0.2},
        flow={"preset": "planar_extension", "epsilon_dot": 1.0},
        run={"steps": 10, "seed": 1},
        measurement={"sample_every": 5, "core_margin": margin, "bins": 2},
    )
    if chains is None:
        del d["fluid"]
    return d


def test_core_margin_shrinks_the_measured_region_and_is_checked():
    from vrheo.experiment import Experiment
    from vrheo.io.config import physics_warnings

    cfg = validate_experiment(_extension({"N": 2}, 1.6, l_core=4.8))
    exp = Experiment(cfg)
    core_lo, core_hi = exp.domain.core_lo, exp.domain.core_hi
    np.testing.assert_allclose(exp.recorder.lo[:2], core_lo[:2] + 1.6)
    np.testing.assert_allclose(exp.recorder.hi[:2], core_hi[:2] - 1.6)
    # the chains sampled are those whose centre lies in the shrunk region
    np.testing.assert_allclose(exp.chains.region[0][:2], core_lo[:2] + 1.6)
    # chains in a boundary flow with less than 2h of margin: a warning
    assert not any("core_margin" in w for w in physics_warnings(cfg))
    low = validate_experiment(_extension({"N": 2}, 0.0))
    assert any("core_margin" in w for w in physics_warnings(low))
    assert not any(
        "core_margin" in w for w in physics_warnings(validate_experiment(
            _extension(None, 0.0)))
    )  # fmt: skip
    for d, allowed in (
        (_extension({"N": 2}, 1.6), "half the core edge, 1.6"),
        (base({"N": 2}, measurement={"core_margin": 0.4}), "boundary-condition"),
        (_extension({"N": 2}, -0.1), "greater than or equal to 0"),
    ):
        with pytest.raises(ConfigProblems) as exc:
            validate_experiment(d)
        msg = str(exc.value)
        assert "measurement.core_margin" in msg and allowed in msg, msg


def test_zip_partner_axes_do_not_split_the_curve():
    from vrheo.experiment.sweep import _flow_curve

    axes = {"flow.gamma_dot": [1.0, 3.0], "run.steps": [4000, 2000]}
    table = [
        {
            "status": "finished",
            "overrides": {"flow.gamma_dot": g, "run.steps": n},
            "results": {"eta_s": {"value": 3.0 + g, "error": 0.1}},
        }
        for g, n in zip(axes["flow.gamma_dot"], axes["run.steps"], strict=True)
    ]
    c = _flow_curve({"mode": "zip", "replicas": 1, "axes": axes}, table, "eta_s")
    assert "series" not in c and c["x"] == [1.0, 3.0]
    assert c["value"] == pytest.approx([4.0, 6.0])

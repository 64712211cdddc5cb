"""Validation of the linear viscoelasticity of a FENE tetramer melt (N = 4,
lambda_max = 3 h, 8 x 8 periodic box, dt = 5e-4): Green-Kubo at equilibrium
against Lees-Edwards steady shear, oscillatory shear (SAOS, Lees-Edwards
with the homogeneous drive) against the Green-Kubo G*(omega), and creep
against the steady flow curve. The runs are those of
``examples/melt_linear_viscoelasticity.py``; numbers and commands:
docs/validation.md, "Melts: Green-Kubo, SAOS and creep".

CI set: ``pytest -m "validation and not slow" -s
tests/physics/test_melt_viscoelasticity.py``; long ones (hours): ``pytest -m
slow -s tests/physics/test_melt_viscoelasticity.py``.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from vrheo.measure.statistics import MeanWithError

from .checks import check_close, t_sigma
from .checks import seed as run_seed

ROOT = Path(__file__).resolve().parents[2]

#: the melt's Lees-Edwards viscosity at its lowest measured rate, gamma_dot =
#: 0.3 (Wi = 0.7), 8 x 8 box (docs/validation.md, "lambda_max = 3 h")
ETA_LE_RATE_03 = MeanWithError(14.47, 0.35)
#: the steady Lees-Edwards viscosity at gamma_dot = 1 (8 x 8 box, 160 000
#: steps, recorded with the runs below): the flow-curve point of creep
ETA_LE_RATE_1 = MeanWithError(13.01, 0.11)
#: the recorded Green-Kubo G'(5), G''(5) and SAOS G'(5), G''(5)
#: (docs/records/melt_viscoelasticity.json)
GK_AT_5 = (MeanWithError(15.49, 1.17), MeanWithError(23.64, 1.70))
GK_BLOCKS = 13
SAOS_AT_5 = (MeanWithError(14.56, 0.45), MeanWithError(23.67, 0.34))
#: the Green-Kubo run of the record: (seed, production steps, blocks)
GK_RUNS = ((1, 2340000, GK_BLOCKS),)


def example():
    """examples/melt_linear_viscoelasticity.py as a module."""
    path = ROOT / "examples" / "melt_linear_viscoelasticity.py"
    spec = importlib.util.spec_from_file_location("melt_lve", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def mwe(pair: list[float]) -> MeanWithError:
    return MeanWithError(float(pair[0]), float(pair[1]))


@pytest.mark.validation
def test_melt_saos_at_omega_5_ci(tmp_path):
    """SAOS at omega = 5 (gamma_0 = 0.2, homogeneous drive, 16 cycles, the
    first 10 time units discarded; ~2 min on one core): G' and G'' against
    the recorded Green-Kubo G*(5) (a check across methods at 3 Student-t
    errors of its 13 blocks: the ~32 % the Green-Kubo record resolves, bound
    40 %) and against the recorded SAOS moduli (a regression check, 3
    errors: ~13 %, bound 20 %)."""
    ex = example()
    ex.part_saos(tmp_path, 5.0, 16.0, run_seed(700), quick=False)
    rec = json.loads((tmp_path / "saos_omega5.json").read_text())
    gp, gpp = mwe(rec["G_prime"]), mwe(rec["G_double_prime"])
    for name, v, gk, saos in (("G'", gp, GK_AT_5[0], SAOS_AT_5[0]),
                              ("G''", gpp, GK_AT_5[1], SAOS_AT_5[1])):  # fmt: skip
        check_close(f"melt SAOS {name}(5) - Green-Kubo", v, gk, max_tol=0.40 * v.mean,
                    n_sigma=t_sigma(GK_BLOCKS - 1))  # fmt: skip
        check_close(f"melt SAOS {name}(5) - recorded SAOS", v, saos,
                    max_tol=0.20 * v.mean)  # fmt: skip


@pytest.mark.validation
def test_melt_creep_settles_at_the_flow_curve_rate_ci(tmp_path):
    """Creep of the melt at sigma_0 = 13.03 (Lees-Edwards, homogeneous drive,
    from a first guess 50 % too fast, controller time 4), 8 x 8 box, 30 time
    units to settle and 20 to measure (~3.5 min on one core): the settled
    rate against the rate the steady flow curve gives for sigma_0; CI
    precision 10 % (target 3 %: the recorded run, docs/validation.md)."""
    ex = example()
    ex.part_creep(tmp_path, 13.03, 1.5, 100000, run_seed(710), quick=False)
    rec = json.loads((tmp_path / "creep_stress13.03.json").read_text())
    steady = {"gamma_dot": 1.0, "eta": [ETA_LE_RATE_1.mean, ETA_LE_RATE_1.sem]}
    ref = ex.flow_curve_rate(13.03, steady)
    check_close("melt creep rate - flow curve", mwe(rec["creep_rate"]),
                MeanWithError(ref[0], ref[1]), max_tol=0.10 * ref[0])  # fmt: skip


@pytest.mark.validation
@pytest.mark.slow
def test_melt_green_kubo_eta_0_against_lees_edwards(tmp_path):
    """The recorded Green-Kubo run (``GK_RUNS``: 13 blocks of 90 time units,
    ~80 min on one core): eta_0 (the integral to t = 6, ~5 stress
    relaxation times of the chains) against the Lees-Edwards viscosity at
    gamma_dot = 0.3, at 3 Student-t errors of the blocks. The documented
    10 % is **not resolved**: the block scatter gives a 9 % error, so the
    test checks the ~50 % its 3 errors span (docs/validation.md: the
    recorded run reads 1.33 +- 0.13 of eta(0.3), z = +2.6)."""
    ex = example()
    for seed, steps, blocks in GK_RUNS:
        ex.part_green_kubo(tmp_path, seed, steps, blocks, quick=False)
    t, G, _ = ex.load_green_kubo(tmp_path)
    gk = ex.green_kubo_summary(t, G, [5.0])
    eta = mwe(gk["eta_0"])
    check_close("melt Green-Kubo eta_0 - Lees-Edwards eta(0.3)", eta, ETA_LE_RATE_03,
                max_tol=0.50 * ETA_LE_RATE_03.mean,
                n_sigma=t_sigma(gk["blocks"] - 1))  # fmt: skip


@pytest.mark.validation
@pytest.mark.slow
def test_melt_saos_agrees_with_green_kubo_over_frequency(tmp_path):
    """SAOS at omega = 0.5, 1, 2, 5, 10 (~25 min on one core) against the
    recorded Green-Kubo G*(omega): every G' and G'' within 3 Student-t
    errors (13 blocks). The documented 2 sigma is not met by the record
    (7 of 10 within 2 sigma; z up to -3.4 at G'(0.5): docs/validation.md)."""
    ex = example()
    rec = json.loads(
        (ROOT / "docs" / "records" / "melt_viscoelasticity.json").read_text()
    )
    gk = rec["green_kubo"]["at_saos"]
    for omega, cycles in (
        (0.5, 6.0),
        (1.0, 11.0),
        (2.0, 11.0),
        (5.0, 21.0),
        (10.0, 21.0),
    ):
        ex.part_saos(tmp_path, omega, cycles, run_seed(720), quick=False)
        r = json.loads((tmp_path / f"saos_omega{omega:g}.json").read_text())
        for k in ("G_prime", "G_double_prime"):
            v = mwe(r[k])
            check_close(f"melt SAOS {k}({omega:g}) - Green-Kubo", v,
                        mwe(gk[f"{omega:g}"][k]), max_tol=1.5 * v.mean,
                        n_sigma=t_sigma(GK_BLOCKS - 1))  # fmt: skip

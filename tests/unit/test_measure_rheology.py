"""Rheological quantities on synthetic Newtonian stress series."""

from __future__ import annotations

import numpy as np
import pytest

from vrheo.flow.poiseuille import (
    ReversePoiseuilleForce,
    reverse_poiseuille_profile,
    reverse_poiseuille_shape_bin_average,
)
from vrheo.measure.profiles import trouton_profile
from vrheo.measure.rheology import (
    newtonian_comparison,
    normal_stress_differences,
    planar_extensional_viscosity,
    principal_stresses,
    reverse_poiseuille_viscosity,
    shear_viscosity,
    strain_rates,
    trouton_ratio,
    uniaxial_extensional_viscosity,
)
from vrheo.measure.statistics import MeanWithError


def newtonian_series(rng, L, eta, p=10.0, noise=0.5, n=4000, dim=3):
    """sigma = -p I + eta (L + L^T) + white noise."""
    Lm = np.zeros((3, 3))
    Lm[:dim, :dim] = np.asarray(L)[:dim, :dim]
    s = -p * np.eye(3) + eta * (Lm + Lm.T)
    out = s[None] + noise * rng.standard_normal((n, 3, 3))
    if dim == 2:
        out[:, 2, :] = 0.0
        out[:, :, 2] = 0.0
    return out


def test_shear_and_normal_stresses(rng):
    L = np.zeros((3, 3))
    L[0, 1] = 2.0
    s = newtonian_series(rng, L, 3.0)
    eta = shear_viscosity(s, 2.0)
    assert eta.covers(3.0, 4.0) and eta.sem < 0.01
    n1, n2 = normal_stress_differences(s)
    assert n1.covers(0.0, 4.0) and n2.covers(0.0, 4.0)
    # measured rate with an error: the error propagates
    eta_m = shear_viscosity(s, MeanWithError(2.0, 0.02))
    assert eta_m.sem > eta.sem
    assert eta_m.mean == pytest.approx(eta.mean)


def test_planar_extension_trouton_four(rng):
    L = np.diag([1.5, -1.5, 0.0])
    s = newtonian_series(rng, L, 3.0, dim=2)
    eta_E = planar_extensional_viscosity(s, 1.5)
    assert eta_E.covers(12.0, 4.0)
    lam = strain_rates(L)["lambda_E"]
    eta_P = planar_extensional_viscosity(s, lam, method="principal")
    assert eta_P.mean == pytest.approx(12.0, rel=0.01)
    tr = trouton_ratio(eta_E, MeanWithError(3.0, 0.03))
    assert tr.covers(4.0, 4.0)


@pytest.mark.filterwarnings("ignore:mean_with_error")
def test_rotated_extension_needs_principal_stresses(rng):
    # gamma_x = gamma_y = e: sigma_xx = sigma_yy but sigma_1 - sigma_2 = 4 eta e
    e = 0.8
    L = np.array([[0.0, e, 0.0], [e, 0.0, 0.0], [0.0, 0.0, 0.0]])
    s = newtonian_series(rng, L, 2.0, noise=0.0, n=3, dim=2)
    s1, s2 = principal_stresses(s)
    np.testing.assert_allclose(s1 - s2, 4 * 2.0 * e)
    assert strain_rates(L)["lambda_E"] == pytest.approx(e)
    assert planar_extensional_viscosity(s, e, "difference").mean == pytest.approx(0)
    assert planar_extensional_viscosity(s, e, "principal").mean == pytest.approx(8.0)


def test_uniaxial_extension_trouton_three(rng):
    eps = 1.0
    L = np.diag([eps, -eps / 2, -eps / 2])
    s = newtonian_series(rng, L, 3.0)
    eta_U = uniaxial_extensional_viscosity(s, eps)
    assert eta_U.covers(9.0, 4.0)
    assert strain_rates(L)["q"] == pytest.approx(0.0)


def test_newtonian_comparison_mixed_flow(rng):
    L = np.array([[0.5, 1.0, 0.0], [0.3, -0.5, 0.0], [0.0, 0.0, 0.0]])
    s = newtonian_series(rng, L, 2.5, dim=2)
    cmp = newtonian_comparison(s, L, 2.5, dim=2)
    assert np.all(cmp.n_sigma() < 4.5)
    wrong = newtonian_comparison(s, L, 3.5, dim=2)
    assert np.any(wrong.n_sigma() > 10)


def test_trouton_profile():
    s = np.zeros((4, 3, 3))
    s[:, 0, 0] = 6.0
    s[:, 1, 1] = -6.0
    np.testing.assert_allclose(trouton_profile(s, 1.0, 3.0), 4.0)
    np.testing.assert_allclose(trouton_profile(s, 1.0, 3.0, "principal"), 4.0)


def test_reverse_poiseuille_fit_recovers_eta(rng):
    Ly, g, rho, eta = 4.0, 6.0, 1.0, 3.0
    edges = np.linspace(0, Ly, 17)
    # exact bin averages of the analytic profile + drift + noise
    v = rho * g / (2 * eta) * reverse_poiseuille_shape_bin_average(edges, Ly) + 0.3
    series = v[None] + 0.05 * rng.standard_normal((2000, 16))
    est, A = reverse_poiseuille_viscosity(edges, series, Ly, g, rho)
    assert est.covers(eta, 4.0)
    assert est.sem < 0.01
    assert reverse_poiseuille_profile(np.array([Ly / 4]), Ly, g, rho, eta)[
        0
    ] == pytest.approx(rho * g * Ly**2 / (32 * eta))


def test_reverse_poiseuille_force_signs():
    class FakeState:
        pos = np.array([[0.0, 0.5, 0.0], [0.0, 2.5, 0.0], [0.0, 1.9, 0.0]])
        mass = np.array([2.0, 2.0, 2.0])
        frozen = np.array([0, 0, 1], dtype=np.uint8)
        force = np.zeros((3, 3))

    class FakeSim:
        state = FakeState()
        L = np.array([4.0, 4.0, 1.0])

    ReversePoiseuilleForce(1.5).add_forces(FakeSim())
    np.testing.assert_allclose(FakeState.force[:, 0], [3.0, -3.0, 0.0])


def test_principal_method_is_not_biased_by_noise(rng):
    # noise much larger than the signal: per-sample sigma_1 - sigma_2 would be
    # biased upward (~ noise^2 / signal); the time-mean stress is not
    L = np.diag([1.0, -1.0, 0.0])
    s = newtonian_series(rng, L, 3.0, noise=20.0, n=20000, dim=2)
    eta_P = planar_extensional_viscosity(s, 1.0, method="principal")
    assert eta_P.covers(12.0, 4.0)
    s1, s2 = principal_stresses(s)
    assert (s1 - s2).mean() > 20.0  # the biased per-sample estimate

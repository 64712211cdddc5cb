"""Lucy kernel: normalisation and moments (docs/theory.md section 1) by quadrature."""

import math

import numpy as np
import pytest
from scipy import integrate

from vrheo.smoothing.lucy import lucy_f_scalar, lucy_prefactors, lucy_w_scalar

H = 0.8


def radial_integral(fn, dim, power=0):
    """int fn(r) r^power d^D r over the ball of radius H."""
    surface = 2 * math.pi if dim == 2 else 4 * math.pi
    val, _ = integrate.quad(
        lambda r: fn(r) * r**power * r ** (dim - 1), 0, H, epsabs=1e-13, epsrel=1e-13
    )
    return surface * val


@pytest.mark.parametrize("dim", [2, 3])
def test_normalisation(dim):
    assert radial_integral(lambda r: lucy_w_scalar(r, H, dim), dim) == pytest.approx(
        1.0, abs=1e-6
    )


@pytest.mark.parametrize("dim", [2, 3])
def test_F_moments(dim):
    # int F r^2 d^D r = D ; int F d^D r = 10/h^2 (2D), 10.5/h^2 (3D)
    f = lambda r: lucy_f_scalar(r, H, dim)  # noqa: E731
    assert radial_integral(f, dim, 2) == pytest.approx(dim, abs=1e-6)
    expected = (10.0 if dim == 2 else 10.5) / H**2
    assert radial_integral(f, dim, 0) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("dim", [2, 3])
def test_F_is_minus_dWdr_over_r(dim):
    r = np.linspace(0.05, 0.75, 15)
    eps = 1e-6
    for x in r:
        dw = (lucy_w_scalar(x + eps, H, dim) - lucy_w_scalar(x - eps, H, dim)) / (
            2 * eps
        )
        assert -dw / x == pytest.approx(lucy_f_scalar(x, H, dim), rel=1e-6)


@pytest.mark.parametrize("dim", [2, 3])
def test_grad_moment_is_minus_identity(dim):
    # int x (x) grad W d^D r = -I, with grad W = -F r  ->  int F x_a x_b = delta_ab
    f = lambda r: lucy_f_scalar(r, H, dim)  # noqa: E731
    per_axis = radial_integral(f, dim, 2) / dim
    assert per_axis == pytest.approx(1.0, abs=1e-6)


def test_support_and_prefactors():
    assert lucy_w_scalar(H, H, 2) == 0.0
    assert lucy_f_scalar(1.01 * H, H, 3) == 0.0
    w0, f0 = lucy_prefactors(H, 2)
    assert w0 == pytest.approx(5 / math.pi / H**2)
    assert f0 == pytest.approx(60 / math.pi / H**4)
    with pytest.raises(ValueError, match="dim"):
        lucy_prefactors(H, 4)

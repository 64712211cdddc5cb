"""Shared pieces of the validation tests: seeds, reference values, 3-sigma checks.

* ``seed(base)``: every validation run draws its seed through this function,
  so that the whole tier can be rerun on independent trajectories with
  ``VRHEO_VALIDATION_SEED=k`` (k = 0, the default, gives the recorded seeds).
  That is how the pass rate of the tier is measured (docs/validation.md,
  "Flakiness").
* ``check_close``: the tolerance of a comparison is 3 combined standard errors
  of the measurement (and of the reference, when that is measured too); the
  check also asserts that this 3-sigma tolerance is no wider than the
  tolerance documented for the CI test, so that a run too short to resolve the
  claim fails instead of passing on noise.
* ``VRHEO_VALIDATION_LOG=path``: every check appends one JSON line (test,
  quantity, value, error, reference, tolerance, pass) to ``path``; the
  flakiness report and the CI column of docs/validation.md come from it.
"""

from __future__ import annotations

import json
import math
import os

from vrheo.measure.statistics import MeanWithError

N_SIGMA = 3.0

#: The paper fluid's own shear viscosity over its input eta: boundary-free
#: shear-wave decay extrapolated to k -> 0 (docs/validation.md, "Reference
#: methods"; slow test ``test_shear_wave_viscosity_extrapolated_to_zero_wavenumber``,
#: 320 + 120 replicas). The SDPD discretisation puts it 4 % above the input.
FLUID_ETA_OVER_INPUT = MeanWithError(1.041, 0.010, n=440)


def t_sigma(n_dof: int) -> float:
    """The 3-sigma-equivalent two-sided quantile of Student's t with ``n_dof``.

    For an error bar from ``n_dof + 1`` replicas or blocks the tolerance
    ``t_sigma(n_dof) * sem`` has the false-alarm rate of 3 sigma of a normal
    law (p = 0.0027): 4.09 for 9 dof, 3.54 for 15, 3.0 for many.
    """
    from scipy.stats import t as student_t

    return float(student_t.isf(0.0027 / 2, n_dof))


#: The same at the wavenumber of a 4 x 4 reverse-Poiseuille box's profile,
#: k h = 2 pi h / 4 = 1.26: shear waves of that wavelength, 120 replicas
#: (docs/validation.md). SDPD's transverse viscosity falls slightly with k.
FLUID_ETA_OVER_INPUT_KH126 = MeanWithError(1.027, 0.017, n=120)


def seed_offset() -> int:
    """The replica index of the validation tier (``VRHEO_VALIDATION_SEED``)."""
    return int(os.environ.get("VRHEO_VALIDATION_SEED", "0"))


def seed(base: int) -> int:
    """The seed of a validation run: ``base`` shifted by 1000 per tier replica."""
    return int(base) + 1000 * seed_offset()


def _log(record: dict) -> None:
    path = os.environ.get("VRHEO_VALIDATION_LOG")
    if not path:
        return
    record = {"test": os.environ.get("PYTEST_CURRENT_TEST", "?").split(" ")[0]} | record
    record["seed_offset"] = seed_offset()
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(record, default=float) + "\n")


def check_close(
    name: str,
    value: MeanWithError,
    expected: float | MeanWithError,
    max_tol: float,
    n_sigma: float = N_SIGMA,
) -> float:
    """Assert ``|value - expected| <= n_sigma sigma <= max_tol``.

    ``sigma`` combines the standard error of ``value`` with that of
    ``expected`` when it is a measured ``MeanWithError``; ``max_tol`` is the
    documented tolerance of the test (absolute, in the units of ``value``).
    Returns the z-score.
    """
    exp_mean = expected.mean if isinstance(expected, MeanWithError) else expected
    exp_sem = expected.sem if isinstance(expected, MeanWithError) else 0.0
    sigma = math.hypot(value.sem, exp_sem)
    dev = value.mean - exp_mean
    z = dev / sigma if sigma > 0 else math.inf
    tol = n_sigma * sigma
    ok_dev = abs(dev) <= tol
    ok_prec = tol <= max_tol
    _log({
        "quantity": name, "value": value.mean, "sem": value.sem,
        "expected": exp_mean, "expected_sem": exp_sem, "z": z, "tol": tol,
        "max_tol": max_tol, "passed": bool(ok_dev and ok_prec),
    })  # fmt: skip
    print(
        f"\n[check] {name}: {value.mean:.5g} +- {value.sem:.2g} vs {exp_mean:.5g}"
        f" (+- {exp_sem:.2g}): z = {z:+.2f}, tolerance {tol:.3g} (max {max_tol:.3g})"
    )
    assert ok_prec, (
        f"{name}: 3-sigma tolerance {tol:.3g} wider than the documented {max_tol:.3g}"
    )
    assert ok_dev, f"{name}: {value} differs from {exp_mean} by {z:+.2f} sigma"
    return z


def check_within(
    name: str,
    value: MeanWithError,
    expected: float,
    target: float,
    n_sigma: float = N_SIGMA,
) -> float:
    """Assert ``|value - expected| + n_sigma * sem <= target``: within the target,
    resolved at 3 sigma.

    For claims of the form "agrees within X" where a small systematic
    difference is physical (a slip length, a discretisation): the deviation
    may be non-zero, but the claim must hold with the statistical error
    added. Returns the deviation in units of ``target``.
    """
    dev = value.mean - expected
    worst = abs(dev) + n_sigma * value.sem
    _log({
        "quantity": name, "value": value.mean, "sem": value.sem,
        "expected": expected, "z": dev / value.sem if value.sem > 0 else math.inf,
        "target": target, "worst": worst, "passed": worst <= target,
        "kind": "within",
    })  # fmt: skip
    print(
        f"\n[check] {name}: {value.mean:.5g} +- {value.sem:.2g} vs {expected:.5g}:"
        f" |dev| + {n_sigma:.2f} sem = {worst:.3g} (target {target:.3g})"
    )
    assert worst <= target, (
        f"{name}: |dev| + {n_sigma:.2f} sem = {worst:.3g} > {target}"
    )
    return dev / target


def check_below(name: str, value: float, bound: float) -> None:
    """Assert an upper bound that has no error bar of its own (logged)."""
    _log({"quantity": name, "value": value, "bound": bound, "passed": value <= bound})
    print(f"\n[check] {name}: {value:.4g} <= {bound:.4g}")
    assert value <= bound, f"{name}: {value:.4g} above the bound {bound:.4g}"


def check_greater(
    name: str, a: MeanWithError, b: MeanWithError | float, n_sigma: float = N_SIGMA
) -> float:
    """Assert ``a > b`` by more than ``n_sigma`` combined standard errors."""
    b_mean = b.mean if isinstance(b, MeanWithError) else float(b)
    b_sem = b.sem if isinstance(b, MeanWithError) else 0.0
    sigma = math.hypot(a.sem, b_sem)
    z = (a.mean - b_mean) / sigma if sigma > 0 else math.inf
    _log({
        "quantity": name, "value": a.mean, "sem": a.sem, "expected": b_mean,
        "expected_sem": b_sem, "z": z, "passed": z > n_sigma, "kind": "greater",
    })  # fmt: skip
    print(f"\n[check] {name}: {a} > {b_mean:.5g} (+- {b_sem:.2g}): z = {z:+.2f}")
    assert z > n_sigma, f"{name}: {a} not above {b_mean} by {n_sigma} sigma (z={z})"
    return z

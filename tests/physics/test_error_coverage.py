"""Coverage of the error bars over the full range of lengths and correlation times.

The sweep behind the tables of docs/validation.md, "Error bars: coverage of the
estimators": 1000 seeds per case (other seeds than the unit tests,
``tests/unit/test_error_coverage.py``, which check a subset with the same
helpers). Run with ``python -m pytest -m slow tests/physics/test_error_coverage.py
-s``; each test prints its table (a few minutes on one core in all).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.unit.test_error_coverage import (
    MU,
    P1,
    VAR_TOL,
    ar1_case,
    band,
    coverage,
    flow_sampler_z,
    t_coverage,
    transverse_z,
    two_scale_case,
    z_of_series,
)
from vrheo.measure.statistics import (
    MeanWithError,
    difference_of,
    mean_with_error,
    ratio_of,
)

N = 1000
SEED = 7_350_113
METHODS = ("pymbar", "blocks", "conservative")


def cell(z) -> str:
    f, v = coverage(z)
    ok = abs(f - P1) <= band(len(z)) and abs(v - 1.0) <= VAR_TOL
    return f"{f:.3f} / {v:.2f}" + ("" if ok else " *")


def nominal(z) -> bool:
    f, v = coverage(z)
    return abs(f - P1) <= band(len(z)) and abs(v - 1.0) <= VAR_TOL


@pytest.mark.validation
@pytest.mark.slow
def test_mean_with_error_coverage_sweep():
    print(
        f"\n{N} seeds; |z|<1 fraction / <z^2> (* outside the band); band +-"
        f"{band(N):.3f}"
    )
    print("| case | n / g | exact sem | " + " | ".join(METHODS) + " |")
    rows = []
    for n in (100, 300, 1000, 2000):
        for tau in (1, 3, 10, 30, 50):
            X, sem, ng = ar1_case([SEED, 1, n, tau], N, n, tau)
            rows.append((f"AR(1) n={n} tau={tau}", ng, X, sem, "ar"))
    for n in (300, 1000, 2000):
        for tf, ts, w in ((0.5, 10, 0.1), (1, 20, 0.1), (1, 30, 0.05), (2, 50, 0.05)):
            X, sem, ngs = two_scale_case(
                [SEED, 2, n, int(10 * tf), ts], N, n, tf, ts, w
            )
            rows.append((f"2-scale n={n} {tf}+{ts} ({w})", ngs, X, sem, "2s"))
    results = {}
    for label, ng, X, sem, kind in rows:
        z = {m: z_of_series(X, m) for m in METHODS}
        zx = (X.mean(axis=1) - MU) / sem
        results[label] = (ng, kind, z, zx)
        print(
            f"| {label} | {ng:.0f} | {cell(zx)} | "
            + " | ".join(cell(z[m]) for m in METHODS)
            + " |"
        )
    for label, (ng, kind, z, zx) in results.items():
        assert abs(coverage(zx)[0] - P1) <= band(N), label  # the harness
        # the conservative estimator from n/g = 20 (one time scale) and from
        # n/g_slow = 25 (a slow tail): never optimistic; nominal up to n/g = 100,
        # above it at most ~10 % large
        if (kind == "ar" and ng >= 20) or (kind == "2s" and ng >= 25):
            f, v = coverage(z["conservative"])
            assert f >= P1 - band(N) and v <= 1.0 + VAR_TOL, label
            assert v >= 0.8, label
            if ng <= 100:
                assert nominal(z["conservative"]), label
        # pymbar: nominal only where it has both many samples and no slow tail
        if kind == "ar" and ng >= 50:
            assert nominal(z["pymbar"]), label


@pytest.mark.validation
@pytest.mark.slow
def test_jackknife_coverage_sweep():
    print(f"\n{N} seeds; |z|<1 fraction / <z^2>; t: P(|t_(nb-1)| < 1)")
    for n_samples, block, tau in (
        (400, 80, 1),
        (400, 40, 1),
        (400, 20, 1),
        (400, 10, 1),
        (400, 20, 5),
        (400, 80, 5),
    ):
        nb = n_samples // block
        z = np.array(
            [
                flow_sampler_z(
                    [SEED, 3, n_samples, block, tau, i], n_samples, block, tau
                )
                for i in range(N)
            ]
        )
        print(
            f"| FlowFieldSampler L_xy, {nb} blocks of {block}, tau={tau} | "
            f"{cell(z)} | t {t_coverage(nb - 1):.3f} |"
        )
        if nb >= 20 and block >= 20 * tau:
            assert nominal(z)
    for nb in (5, 8, 20):
        z = np.array([transverse_z([SEED, 4, nb, i], 20_000, nb) for i in range(N)])
        for q in range(2):
            print(
                f"| transverse_viscosity mode {q + 1}, {nb} blocks | "
                f"{cell(z[:, q])} | t {t_coverage(nb - 1):.3f} |"
            )
            if nb >= 20:
                assert nominal(z[:, q])


@pytest.mark.validation
@pytest.mark.slow
def test_propagation_coverage_sweep():
    print(f"\n{N} seeds; ratio_of 12/3 and difference_of 12-3")
    for rel in (0.01, 0.05, 0.1, 0.2):
        rng = np.random.default_rng([SEED, 5, int(1000 * rel)])
        a = 12.0 * (1.0 + rel * rng.standard_normal(N))
        b = 3.0 * (1.0 + rel * rng.standard_normal(N))
        zr, zd = [], []
        for x, y in zip(a, b, strict=True):
            mx, my = MeanWithError(x, 12.0 * rel), MeanWithError(y, 3.0 * rel)
            r, d = ratio_of(mx, my), difference_of(mx, my)
            zr.append((r.mean - 4.0) / r.sem)
            zd.append((d.mean - 9.0) / d.sem)
        print(
            f"| exact inputs, relative sem {rel} | ratio {cell(zr)} | "
            f"difference {cell(zd)} |"
        )
        if rel <= 0.1:
            assert nominal(zr) and nominal(zd)
    for method in METHODS:
        for n, tau in ((300, 10), (1000, 10), (2000, 30)):
            X, _, _ = ar1_case([SEED, 6, n, tau, 1], N, n, tau)
            Y, _, _ = ar1_case([SEED, 6, n, tau, 2], N, n, tau)
            X, Y = 4.0 * (X - MU) + 12.0, 0.5 * (Y - MU) + 3.0
            zr, zd = [], []
            for x, y in zip(X, Y, strict=True):
                kw = {"equilibrate": False, "method": method, "min_n_eff": 0.0}
                mx, my = mean_with_error(x, **kw), mean_with_error(y, **kw)
                r, d = ratio_of(mx, my), difference_of(mx, my)
                zr.append((r.mean - 4.0) / r.sem)
                zd.append((d.mean - 9.0) / d.sem)
            print(
                f"| {method} inputs, AR(1) n={n} tau={tau} | ratio {cell(zr)} | "
                f"difference {cell(zd)} |"
            )

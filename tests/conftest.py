"""Shared fixtures: tiny seeded systems of the paper's fluid."""

from __future__ import annotations

import os

import numpy as np
import pytest

import vrheo as vr

#: set in pytest-xdist worker processes
XDIST_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")

PAPER = {"rho0": 1.0, "dx": 0.2, "h": 0.8, "eta": 3.0, "c": 80.0, "kT": 1.0}


def make_fluid_sim(
    dim: int = 2,
    edge: float = 4.0,
    seed: int = 1,
    dt: float | None = 1e-4,
    lattice: str | None = None,
    jitter: float = 0.0,
    **fluid_kw,
) -> vr.Simulation:
    """A periodic box of the paper's fluid at equilibrium temperature."""
    box = vr.Box((edge,) * dim)
    pos = vr.lattice_positions(box, PAPER["dx"], lattice)
    if jitter:
        from vrheo.geometry.lattice import jitter as jit

        pos = jit(pos, box, jitter, seed + 1000)
    n = pos.shape[0]
    m = PAPER["rho0"] * box.volume / n
    kw = {"eta": PAPER["eta"], "c": PAPER["c"], "kT": PAPER["kT"]}
    kw.update(fluid_kw)
    fluid = vr.SDPDFluid(dim=dim, h=PAPER["h"], **kw)
    vel = vr.maxwell_boltzmann(n, dim, fluid.kT, m, seed)
    st = vr.State(box, pos, vel, mass=m)
    return vr.Simulation(st, fluid, dt=dt, seed=seed)


@pytest.fixture
def rng() -> np.random.Generator:
    """A NumPy generator with a fixed seed."""
    return np.random.default_rng(20261213)


@pytest.fixture
def fluid_sim_factory():
    """Factory of small paper-fluid simulations."""
    return make_fluid_sim


def _default_threads() -> int:
    """Numba threads a test starts with: all of them, or one under pytest-xdist
    (``pytest -n 2``: two worker processes of one thread each fill two cores
    and keep both busy while the other compiles a kernel). Tests that compare
    thread counts set them themselves; NUMBA_NUM_THREADS stays the machine's."""
    import numba

    if XDIST_WORKER:
        return 1
    return int(numba.config.NUMBA_NUM_THREADS)


def pytest_configure(config):
    # experiments run with $VRHEO_THREADS threads unless run.threads says
    # otherwise; CLI subprocesses inherit it
    if XDIST_WORKER:
        os.environ.setdefault("VRHEO_THREADS", "1")


@pytest.fixture(autouse=True)
def _default_numba_threads():
    """Every test starts with the default Numba threads: an experiment or a
    micro cell with ``run.threads = 1`` sets the process's thread count, and a
    later test that builds a Simulation directly would run on one thread."""
    import numba

    numba.set_num_threads(_default_threads())
    before = os.environ.get("NUMBA_NUM_THREADS")
    yield
    # Numba re-reads NUMBA_NUM_THREADS at every compilation and raises once its
    # threads run; code that changes it in this process breaks every later test
    assert os.environ.get("NUMBA_NUM_THREADS") == before, (
        "the test changed NUMBA_NUM_THREADS in the test process"
    )

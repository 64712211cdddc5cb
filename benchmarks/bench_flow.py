"""Cost of the arbitrary-flow boundary condition next to the engine's step.

Usage::

    NUMBA_NUM_THREADS=1 python benchmarks/bench_flow.py [--dim 2] [--steps 600]

Paper case (docs/theory.md section 8): rho0 = 1, dx = 0.2, h = 0.8, eta = 3,
c = 80, kT = 1,
l = 8h, l_bc = 2h, l_0 = 3.75h, planar extension eps_dot = 1 (2D: 6084
particles), automatic dt, N_u = 10. Measured, after a warm-up that compiles:

* ``engine``: seconds per step of the bare SDPD step (no operations);
* ``region``: one region classification of all particles (the bookkeeping);
* ``imposition``: one ``VelocityImposition`` call at an imposition step
  (classification + field evaluation + Gaussians + reset), per step = / N_u;
* ``sampler``: one ``FlowFieldSampler`` sample (0.5 h bins of the core);
* ``end_to_end``: seconds per step with the imposition attached (blocks
  interleaved with the bare run, medians, so that machine load cancels).

Target: imposition + bookkeeping < 10 % of a step at N_u = 10.
Writes ``benchmarks/results/bench_flow.json`` with the machine information.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

import vrheo as vr
from vrheo.flow.domain import FlowDomain
from vrheo.flow.fields import planar_extension, uniaxial_extension
from vrheo.flow.imposition import VelocityImposition
from vrheo.flow.metrics import FlowFieldSampler

H = 0.8


def _best(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench(dim: int, steps: int, n_u: int) -> dict:
    """All timings of one case (see the module docstring)."""
    dom = FlowDomain(8 * H, 2 * H, 3.75 * H, 0.2, dim)
    xc = dom.center
    f = planar_extension(1.0, x_c=xc) if dim == 2 else uniaxial_extension(1.0, x_c=xc)
    fluid = vr.SDPDFluid(dim, H)
    v_flow = float(np.abs(f(np.array([dom.bc_hi]))).max())

    def make_sim(with_bc: bool) -> vr.Simulation:
        st = dom.build(fluid, seed=1, field=f, flow_init="inner")
        sim = vr.Simulation(st, fluid, dt=None, seed=1, v_flow=v_flow)
        if with_bc:
            sim.add(VelocityImposition(f, dom, period=n_u))
        return sim

    sim = make_sim(False)
    sim2 = make_sim(True)
    sim.run(20)  # compile / load
    sim2.run(20)
    # interleave blocks of the two runs so that a shared machine's load
    # affects both alike; medians of the per-block times
    block = max(10 * n_u, 50)
    t_bare, t_bc = [], []
    for _ in range(max(1, steps // block)):
        t0 = time.perf_counter()
        sim.run(block)
        t_bare.append((time.perf_counter() - t0) / block)
        t0 = time.perf_counter()
        sim2.run(block)
        t_bc.append((time.perf_counter() - t0) / block)
    builds = (sim.nlist.n_builds, sim2.nlist.n_builds)
    t_engine = float(np.median(t_bare))
    t_e2e = float(np.median(t_bc))

    imp = VelocityImposition(f, dom, period=n_u)
    sim.add(imp)
    sim.state.step = (sim.state.step // n_u) * n_u  # an imposition step
    imp(sim)  # compile
    t_imp = _best(lambda: imp(sim), 50)
    t_region = _best(lambda: imp.classify(sim.state), 50)
    samp = FlowFieldSampler(dom, f, bin_size=0.5 * H)
    st = sim.state
    samp.sample(st.pos, st.vel, st.mass, st.d)
    t_samp = _best(lambda: samp.sample(st.pos, st.vel, st.mass, st.d), 50)

    n = sim.state.n
    counts = dom.counts(sim.state.pos)
    return {
        "dim": dim,
        "n_particles": n,
        "N_core": counts["N_core"],
        "N_bc": counts["N_bc"],
        "N_0": counts["N_0"],
        "N_u": n_u,
        "dt": sim.dt,
        "steps": steps,
        "engine_s_per_step": t_engine,
        "engine_particle_steps_per_s": n / t_engine,
        "region_s_per_call": t_region,
        "imposition_s_per_call": t_imp,
        "imposition_per_step_fraction": t_imp / n_u / t_engine,
        "imposition_per_step_fraction_at_N_u_1": t_imp / t_engine,
        "region_per_step_fraction_if_every_step": t_region / t_engine,
        "sampler_s_per_sample": t_samp,
        "sampler_fraction_of_step": t_samp / t_engine,
        "end_to_end_s_per_step": t_e2e,
        "end_to_end_particle_steps_per_s": n / t_e2e,
        "end_to_end_overhead": t_e2e / t_engine - 1.0,
        # the bare run's flow decays (no imposition), so it rebuilds its
        # neighbour list less often: part of the end-to-end difference is the
        # cost of a flowing system, not of the imposition
        "neighbour_builds_bare_vs_bc": list(builds),
    }


def main() -> None:
    """Run the benchmark, print a table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, nargs="+", default=[2])
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--n-u", type=int, default=10)
    args = ap.parse_args()
    cases = [bench(d, args.steps, args.n_u) for d in args.dim]
    for c in cases:
        print(
            f"{c['dim']}D N={c['n_particles']}: engine "
            f"{c['engine_particle_steps_per_s']:.3g} particle-steps/s "
            f"({c['engine_s_per_step'] * 1e3:.2f} ms/step); imposition "
            f"{c['imposition_s_per_call'] * 1e3:.3f} ms/call = "
            f"{100 * c['imposition_per_step_fraction']:.2f} % of a step at N_u="
            f"{c['N_u']} (region bookkeeping {c['region_s_per_call'] * 1e6:.0f} us "
            f"included); sampler {c['sampler_s_per_sample'] * 1e3:.3f} ms/sample "
            f"= {100 * c['sampler_fraction_of_step']:.1f} %; end-to-end "
            f"{c['end_to_end_particle_steps_per_s']:.3g} particle-steps/s "
            f"({100 * c['end_to_end_overhead']:+.1f} %; neighbour-list builds "
            f"bare/bc {c['neighbour_builds_bare_vs_bc']})"
        )
    out = {
        "benchmark": "bench_flow",
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "numba": numba.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
        "cases": cases,
    }
    path = Path(__file__).parent / "results" / "bench_flow.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""Cost of IK stress sampling relative to an SDPD step.

Usage::

    NUMBA_NUM_THREADS=1 python benchmarks/bench_stress.py [--steps 50] [--edge 8]

Paper fluid (rho0 = 1, dx = 0.2, h = 0.8, eta = 3, c = 80, kT = 1), 2D
periodic box of edge ``--edge`` (default 8: 1600 particles), automatic dt,
after a warm-up that compiles/loads the kernels. For each case the run is
repeated and the fastest repetition kept (the machine is shared):

* ``step``: seconds per bare step (no operations), best of ``--repeats``
  chunks of ``--steps`` steps;
* ``sample_<case>``: seconds per ``StressSampler`` call (on the same state,
  best of ``--repeats`` chunks of ``--steps`` calls); the relative cost of
  sampling every ``k`` steps is ``t_sample / (k t_step)``;
* ``end_to_end_<case>_every_<k>``: seconds per step with the sampler attached
  (noisier on a shared machine; for reference);
* ``force_pass`` / ``force_pass_with_fused_{box,core,slabs20}_virial``:
  seconds per force pass (``compute_forces``) without and with the virial of
  the whole box, the core or the 20 slabs summed in it, interleaved on the
  same state; the excess is added to the ``*_fused`` sampler call in the
  relative cost.

Cases: ``core`` (one bin = the central half of each edge, in a pass of its
own), ``core_fused`` (the same, summed inside the integrator's force pass
with segment fractions: the default for one bin), ``box`` (whole box, one
bin, in a pass of its own), ``box_fused`` (the same, summed inside the force
pass: the default for the whole box), ``slabs20`` (20 slabs across the
core), and each ``*_norandom`` without the random virial
(``random_virial=False``). Targets, every step: core < 21 %, whole box
< 14.5 %, 20 slabs < 30 %; every 10 steps < 5 %.
Writes ``benchmarks/results/bench_stress.json`` with the machine information.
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
from vrheo.measure.stress import StressSampler


def make_sim(edge: float, seed: int = 1) -> vr.Simulation:
    """A periodic 2D box of the paper fluid."""
    box = vr.Box((edge, edge))
    pos = vr.lattice_positions(box, 0.2)
    n = pos.shape[0]
    m = box.volume / n
    st = vr.State(box, pos, vr.maxwell_boltzmann(n, 2, 1.0, m, seed), mass=m)
    return vr.Simulation(st, vr.SDPDFluid(2, 0.8), seed=seed)


class _WantsVirial:
    """An operation that only asks the engine for the fused virial (of the
    whole box, or over a sampler's ``BinGrid``)."""

    period = 1

    def __init__(self, grid=None) -> None:
        self.pair_virial_grid = grid

    def wants_pair_virial(self, step: int) -> bool:
        return True

    def __call__(self, sim: vr.Simulation) -> None:
        pass


def force_pass_times(
    sim: vr.Simulation, calls: int, repeats: int, want: _WantsVirial
) -> tuple:
    """Fastest seconds per ``compute_forces(predictor=True)`` without and with
    ``want`` asking for the fused virial, the two interleaved."""
    best = [float("inf"), float("inf")]
    for _ in range(repeats):
        for k in (0, 1):
            if k:
                sim.add(want)
            t0 = time.perf_counter()
            for _ in range(calls):
                sim.compute_forces(predictor=True)
            best[k] = min(best[k], (time.perf_counter() - t0) / calls)
            if k:
                sim.remove(want)
    return best[0], best[1]


def time_per_step(sim: vr.Simulation, steps: int, repeats: int) -> float:
    """Fastest of ``repeats`` runs of ``steps`` steps, seconds per step."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run(steps)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def main() -> None:
    """Run the benchmark, print and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--edge", type=float, default=8.0)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = ap.parse_args()

    edge = args.edge
    sim = make_sim(edge)
    sim.run(50)  # warm-up: compile/load, list build
    regions = {
        "core": ((0.25 * edge, 0.25 * edge), (0.75 * edge, 0.75 * edge)),
        "box": None,
        "box_fused": None,
        "core_fused": ((0.25 * edge, 0.25 * edge), (0.75 * edge, 0.75 * edge)),
        "slabs20": ((0.25 * edge, 0.25 * edge), (0.75 * edge, 0.75 * edge)),
        "slabs20_fused": ((0.25 * edge, 0.25 * edge), (0.75 * edge, 0.75 * edge)),
    }
    bins = {"core": 1, "box": 1, "box_fused": 1, "core_fused": 1}
    bins |= {"slabs20": (1, 20), "slabs20_fused": (1, 20)}
    # the same without the random virial (StressSampler(random_virial=False):
    # zero-mean part left out, pair random numbers skipped)
    for name in list(regions):
        regions[name + "_norandom"] = regions[name]
        bins[name + "_norandom"] = bins[name]
    rand = {name: not name.endswith("_norandom") for name in regions}
    # "box", "core": a pass of their own; "box_fused", "core_fused": the
    # virial summed inside the integrator's force pass (the default for one
    # bin), the core's weighted by segment fractions
    fused = {name: "fused" in name for name in regions}

    def sampler(name: str, every: int) -> StressSampler:
        return StressSampler(
            regions[name],
            bins[name],
            period=every,
            random_virial=rand[name],
            fused_virial=fused[name],
        )

    # warm up every sampler kernel once
    for name in regions:
        s = sampler(name, 1)
        sim.add(s)
        sim.run(2)
        sim.remove(s)

    results: dict[str, float] = {}
    t_step = time_per_step(sim, args.steps, args.repeats)
    results["step"] = t_step
    # the force pass with and without the fused virial, interleaved on the
    # same state (a difference of two noisy step timings is too noisy)
    t_plain, t_fused = force_pass_times(sim, args.steps, args.repeats, _WantsVirial())
    fused_pass = {"box": t_fused}
    for case in ("core", "slabs20"):
        probe = sampler(case + "_fused", 1)
        probe.attach(sim)
        t_p, fused_pass[case] = force_pass_times(
            sim, args.steps, args.repeats, _WantsVirial(probe.grid)
        )
        t_plain = min(t_plain, t_p)
    results["force_pass"] = t_plain
    for case, t in fused_pass.items():
        results[f"force_pass_with_fused_{case}_virial"] = t
    for name in regions:
        s = sampler(name, 1)
        if fused[name]:
            sim.add(s)  # one step so that this step's fused virial exists
            sim.run(1)
            sim.remove(s)
        else:
            s.attach(sim)
        best = float("inf")
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            for _ in range(args.steps):
                s(sim)
            best = min(best, (time.perf_counter() - t0) / args.steps)
        results[f"sample_{name}"] = best
        for every in (1, 10):
            s = sampler(name, every)
            sim.add(s)
            t = time_per_step(sim, args.steps, args.repeats)
            sim.remove(s)
            results[f"end_to_end_{name}_every_{every}"] = t
    t_step2 = time_per_step(sim, args.steps, args.repeats)  # drift check
    results["step_after"] = t_step2
    t_ref = min(t_step, t_step2)
    extra = {case: max(t - t_plain, 0.0) for case, t in fused_pass.items()}
    for case, t in extra.items():
        results[f"fused_{case}_virial_in_force_pass"] = t
    rel = {}
    for name in regions:
        for every in (1, 10):
            t_x = extra[name.split("_")[0]] if fused[name] else 0.0
            t_s = results[f"sample_{name}"] + t_x
            rel[f"{name}_every_{every}"] = t_s / (every * t_ref)
            e2e = results[f"end_to_end_{name}_every_{every}"]
            rel[f"{name}_every_{every}_end_to_end"] = (e2e - t_ref) / t_ref
    targets = {
        "core_fused_every_1": 0.21,
        "core_fused_every_10": 0.05,
        "box_fused_every_1": 0.145,
        "box_fused_every_10": 0.05,
        "slabs20_fused_every_1": 0.30,
    }
    out = {
        "benchmark": "bench_stress",
        "n_particles": sim.state.n,
        "dim": 2,
        "dt": sim.dt,
        "steps_per_repeat": args.steps,
        "repeats": args.repeats,
        "seconds_per_step": results,
        "relative_cost": rel,
        "targets": targets,
        "met": {k: rel[k] < v for k, v in targets.items()},
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpu_count": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "numba": numba.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
    }
    print(
        f"N = {sim.state.n}, dt = {sim.dt:.3g}, bare step {t_ref * 1e3:.3f} ms "
        f"({sim.state.n / t_ref:.3g} particle-steps/s)"
    )
    for k, v in rel.items():
        tgt = targets.get(k)
        flag = "" if tgt is None else f"  (target < {tgt:.0%}: {v < tgt})"
        print(f"  {k:22s} +{v:7.1%}{flag}")
    path = Path(args.out)
    path.mkdir(parents=True, exist_ok=True)
    (path / "bench_stress.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path / 'bench_stress.json'}")


if __name__ == "__main__":
    main()

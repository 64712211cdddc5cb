"""Engine throughput: particle-steps per second of the paper's SDPD fluid.

Usage::

    python benchmarks/bench_engine.py            # 2D N~1e4, 4e4; 3D N~3e4; 1, 2 threads
    python benchmarks/bench_engine.py --scaling  # adds 2D N~1e5, 1e6; 3D N~2.4e5, 1e6
    python benchmarks/bench_engine.py --noise gaussian

Each case runs in a fresh subprocess (so ``NUMBA_NUM_THREADS`` and the peak
memory are per case), after a warm-up that compiles/loads the cached kernels.
Results are printed and written to ``benchmarks/results/bench_engine.json``
with the machine information. Paper fluid: rho0 = 1, dx = 0.2, h = 4 dx,
eta = 3, c = 80, kT = 1, dt = 1e-4.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
import numpy as np
import numba
import vrheo as vr
dim, edge, steps, noise = {dim}, {edge}, {steps}, {noise!r}
box = vr.Box((edge,) * dim)
pos = vr.lattice_positions(box, 0.2)
n = pos.shape[0]
m = box.volume / n
st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, 1), mass=m)
fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0, noise=noise)
sim = vr.Simulation(st, fluid, dt=1e-4, seed=1)
sim.run(max(5, steps // 10))  # warm-up: compile/load kernels, first list build
t0 = time.perf_counter()
sim.run(steps)
el = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps({{
    "dim": dim, "n_particles": n, "threads": numba.get_num_threads(),
    "steps": steps, "seconds": el, "particle_steps_per_s": n * steps / el,
    "ns_per_particle_step": el / (n * steps) * 1e9, "peak_rss_mb": rss,
    "rss_bytes_per_particle": rss * 2**20 / n,
    "neighbour_list_builds": sim.nlist.n_builds, "skin": sim.skin,
    "noise": noise,
}}))
"""


def machine_info() -> dict:
    """CPU, core count, Python and library versions."""
    import numba
    import numpy

    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def run_case(dim: int, edge: float, steps: int, threads: int, noise: str) -> dict:
    """Run one case in a subprocess and return its record."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    code = CHILD.format(dim=dim, edge=edge, steps=steps, noise=noise)
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    """Run the benchmark matrix and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scaling", action="store_true", help="add 2D N=1e5, 1e6; 3D N=2.4e5, 1e6"
    )
    ap.add_argument("--noise", default="uniform", choices=["uniform", "gaussian"])
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument(
        "--out", default=str(Path(__file__).parent / "results" / "bench_engine.json")
    )
    args = ap.parse_args()
    # (dim, box edge, steps): N = (edge/0.2)^dim
    cases = [(2, 20.0, 400), (2, 40.0, 200), (3, 6.2, 100)]
    if args.scaling:
        cases += [(2, 63.2, 100), (2, 200.0, 40), (3, 12.4, 30), (3, 20.0, 12)]
    records = []
    for threads in [int(t) for t in args.threads.split(",")]:
        for dim, edge, steps in cases:
            rec = run_case(dim, edge, steps, threads, args.noise)
            records.append(rec)
            print(
                f"{dim}D N={rec['n_particles']:>8d} threads={threads} "
                f"{rec['particle_steps_per_s']:.3e} particle-steps/s "
                f"({rec['ns_per_particle_step']:.0f} ns/particle-step) "
                f"peak RSS {rec['peak_rss_mb']:.0f} MB "
                f"({rec['rss_bytes_per_particle']:.0f} B/particle)",
                flush=True,
            )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps({"machine": machine_info(), "records": records}, indent=2)
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""vrheo against LAMMPS's SDPD on the same fluid and box, in one interleaved run.

Usage::

    pip install 'vrheo[lammps]'      # the lammps and mpich wheels
    python benchmarks/compare_lammps.py [--rounds 3] [--ranks 2]

The paper's fluid (rho0 = 1, dx = 0.2 on a square or simple-cubic lattice,
h = 0.8, eta = 3, c = 80, kT = 1, dt = 1e-4) in a periodic box: 2D N = 10 000
and 3D N = 29 791. LAMMPS runs ``pair_style sdpd/taitwater/isothermal`` with
``fix sph`` (atom style ``sph``) on ``--ranks`` MPI ranks (``mpiexec -n``), its
neighbour skin 0.1 h; vrheo runs its engine on as many Numba threads, its
skin automatic. Each round runs every case once with each code, LAMMPS first;
a code's figure is its best round. LAMMPS's own timer ("Loop time") is used,
and for vrheo the time of ``Simulation.run``, both after a warm-up run, so
start-up and compilation are left out. The two models differ (LAMMPS: the
Espanol-Revenga coefficients a = b = 5 eta / 3 with a full random matrix;
vrheo: a = 0, b = 2 (D+2) eta, one random number per pair; docs/theory.md
section 4.4): the comparison is of the cost of a step of a fluid of the same
density, kernel and cutoff, not of the same trajectories.

Prints particle-steps per second for both and their ratio; writes
``benchmarks/results/compare_lammps.json``. Without the lammps wheel it says
so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: (dimension, box edge, timed steps): N = (edge / 0.2)^D
CASES = ((2, 20.0, 400), (3, 6.2, 60))
#: ``--quick``: a smoke test of both codes (seconds)
QUICK = ((2, 6.0, 20), (3, 3.0, 5))

LAMMPS_INPUT = """\
dimension {dim}
units lj
atom_style sph
boundary p p p
region box block 0 {edge} 0 {edge} {zlo} {zhi} units box
create_box 1 box
lattice {lattice} {density}
create_atoms 1 box
mass * {mass}
set group all sph/rho 1.0
pair_style sdpd/taitwater/isothermal 1.0 3.0 76787
pair_coeff * * 1.0 80.0 0.8
velocity all create 1.0 4928459 dist gaussian
fix 1 all sph
neighbor 0.08 bin
neigh_modify delay 0 every 1 check yes
timestep 1e-4
thermo 0
run {warm}
run {steps}
"""

VRHEO_CHILD = r"""
import json, time
import vrheo as vr
dim, edge, steps = {dim}, {edge}, {steps}
box = vr.Box((edge,) * dim)
pos = vr.lattice_positions(box, 0.2)
n = pos.shape[0]
m = box.volume / n
st = vr.State(box, pos, vr.maxwell_boltzmann(n, dim, 1.0, m, 1), mass=m)
fluid = vr.SDPDFluid(dim=dim, h=0.8, eta=3.0, c=80.0, kT=1.0)
sim = vr.Simulation(st, fluid, dt=1e-4, seed=1)
sim.run(max(5, steps // 10))
t0 = time.perf_counter()
sim.run(steps)
el = time.perf_counter() - t0
print(json.dumps({{"n": n, "seconds": el, "steps": steps}}))
"""

LOOP = re.compile(
    r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+)"
)


def find_lammps() -> tuple[list[str], dict[str, str]] | None:
    """The ``mpiexec`` and ``lmp`` of the lammps/mpich wheels and the
    environment they need (``LD_LIBRARY_PATH`` on the environment's lib/),
    or None when they are not installed."""
    bindir = Path(sys.executable).parent
    lmp = shutil.which("lmp", path=str(bindir)) or shutil.which("lmp")
    mpiexec = shutil.which("mpiexec", path=str(bindir)) or shutil.which("mpiexec")
    if lmp is None or mpiexec is None:
        return None
    env = dict(os.environ)
    lib = str(Path(sys.prefix) / "lib")
    env["LD_LIBRARY_PATH"] = lib + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    return [mpiexec, lmp], env


def run_lammps(tools, dim: int, edge: float, steps: int, ranks: int) -> dict:
    """One LAMMPS run; its loop time and particle-steps per second."""
    (mpiexec, lmp), env = tools
    text = LAMMPS_INPUT.format(
        dim=dim,
        edge=edge,
        zlo=-0.1 if dim == 2 else 0.0,
        zhi=0.1 if dim == 2 else edge,
        lattice="sq" if dim == 2 else "sc",
        density=(1 / 0.2) ** dim,  # reduced density of a lattice of spacing 0.2
        mass=0.2**dim,
        warm=max(5, steps // 10),
        steps=steps,
    )
    with tempfile.TemporaryDirectory() as tmp:
        inp = Path(tmp) / "in.sdpd"
        inp.write_text(text)
        res = subprocess.run(
            [mpiexec, "-n", str(ranks), lmp, "-in", str(inp), "-log", "none"],
            cwd=tmp, env=env, capture_output=True, text=True, check=False,
        )  # fmt: skip
    loops = LOOP.findall(res.stdout)
    if res.returncode or not loops:
        raise RuntimeError(
            f"LAMMPS failed:\n{res.stdout[-1500:]}\n{res.stderr[-1500:]}"
        )
    sec, _, nsteps, natoms = loops[-1]  # the timed run, after the warm-up
    n = int(natoms)
    return {"n": n, "seconds": float(sec), "steps": int(nsteps),
            "particle_steps_per_s": n * int(nsteps) / float(sec)}  # fmt: skip


def run_vrheo(dim: int, edge: float, steps: int, threads: int) -> dict:
    """One vrheo run in a fresh process on ``threads`` Numba threads."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    src = HERE.parent / "src"
    env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
    code = VRHEO_CHILD.format(dim=dim, edge=edge, steps=steps)
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True,
        check=True,
    )  # fmt: skip
    rec = json.loads(res.stdout.strip().splitlines()[-1])
    rec["particle_steps_per_s"] = rec["n"] * rec["steps"] / rec["seconds"]
    return rec


def main() -> int:
    """Run the rounds, print the table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--ranks", type=int, default=2, help="MPI ranks = Numba threads")
    ap.add_argument("--quick", action="store_true", help="tiny boxes, one round")
    ap.add_argument("--out", default=str(HERE / "results" / "compare_lammps.json"))
    args = ap.parse_args()
    cases = QUICK if args.quick else CASES
    if args.quick:
        args.rounds = 1
    tools = find_lammps()
    if tools is None:
        print(
            "LAMMPS is not installed (pip install 'vrheo[lammps]'): nothing to compare"
        )
        return 0
    raw: dict[str, list[dict]] = {}
    for r in range(args.rounds):
        for dim, edge, steps in cases:
            key = f"{dim}D"
            raw.setdefault(f"{key}_lammps", []).append(
                run_lammps(tools, dim, edge, steps, args.ranks)
            )
            raw.setdefault(f"{key}_vrheo", []).append(
                run_vrheo(dim, edge, steps, args.ranks)
            )
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    summary = {}
    for dim, _, _ in cases:
        key = f"{dim}D"
        lmp = max(x["particle_steps_per_s"] for x in raw[f"{key}_lammps"])
        vr = max(x["particle_steps_per_s"] for x in raw[f"{key}_vrheo"])
        n = raw[f"{key}_vrheo"][0]["n"]
        summary[key] = {
            "n": n,
            "lammps": lmp,
            "vrheo": vr,
            "vrheo_over_lammps": vr / lmp,
        }
        print(
            f"{key} N={n:>6d}  LAMMPS {lmp:.3e}  vrheo {vr:.3e} particle-steps/s  "
            f"vrheo/LAMMPS {vr / lmp:.2f}  ({args.ranks} ranks / threads)"
        )
    out = Path(args.out)
    if args.quick:
        return 0  # a smoke test writes no record
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "compare_lammps", "ranks": args.ranks, "rounds": args.rounds,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), "summary": summary, "raw": raw,
    }, indent=2))  # fmt: skip
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

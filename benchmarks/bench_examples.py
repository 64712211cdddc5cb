"""Production throughput: shipped examples at their own settings, 1 and 2 threads.

Usage::

    python benchmarks/bench_examples.py [--rounds 2]

The engine benchmark (``bench_engine.py``) times a bare fluid at dt = 1e-4.
Production runs differ: the automatic dt is larger (so particles move further
per step, the skin is larger and the list is rebuilt more often), and the
boundary condition, the stress sampling, chains and outputs all run. This
script runs each example below with ``vrheo run --steps S`` in a fresh process
at 1 and then 2 Numba threads, alternating, for ``--rounds`` rounds, and reads
the run's own timer (``results.json``, ``performance``: the stepping loop,
set-up and compilation excluded). It reports particle-steps per second,
simulated time per wall second times N (``N dt steps / s``, the figure that
compares runs at different dt), and the gain of the second thread. Writes
``benchmarks/results/bench_examples.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: (example, steps): a few hundred steps past the first list builds
EXAMPLES = (
    ("simple_shear.toml", 1500),  # the Quickstart: 2D, BC shear, N_u = 10
    ("planar_extension.toml", 1500),  # 2D, BC planar extension
    ("polymer_solution.toml", 1000),  # 2D, FENE 8-mers: chains
    ("uniaxial_extension_3d.toml", 40),  # 3D, N_u = 1, 64 000 particles
)


def run_example(name: str, steps: int, threads: int) -> dict:
    """One ``vrheo run`` of an example; its performance record and dt."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        example = str(ROOT / "examples" / name)
        cmd = [sys.executable, "-m", "vrheo.cli.main", "-q", "run", example,
               "--steps", str(steps), "--out", str(out)]  # fmt: skip
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        if res.returncode:
            raise RuntimeError(f"{name}: {res.stderr[-1500:]}")
        payload = json.loads((out / "results.json").read_text())
    perf = payload["performance"]
    rate = perf["particle_steps_per_s"]
    return {
        "example": name,
        "threads": threads,
        "n_particles": round(rate / perf["steps_per_s"]),
        "dt": payload["dt"],
        "steps": steps,
        "particle_steps_per_s": rate,
        "n_sim_time_per_s": rate * payload["dt"],
        "wall_time_s": perf["wall_time_s"],
    }


def main() -> None:
    """Run the rounds, print the table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_examples.json"))
    args = ap.parse_args()
    raw: list[dict] = []
    for r in range(args.rounds):
        for name, steps in EXAMPLES:
            for threads in (1, 2):
                raw.append(run_example(name, steps, threads))
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    summary = {}
    for name, _ in EXAMPLES:
        best = {
            t: max(
                (x for x in raw if x["example"] == name and x["threads"] == t),
                key=lambda x: x["particle_steps_per_s"],
            )
            for t in (1, 2)
        }
        one, two = best[1], best[2]
        gain = two["particle_steps_per_s"] / one["particle_steps_per_s"]
        summary[name] = {
            "one_thread": one,
            "two_threads": two,
            "second_thread_gain": gain,
        }
        print(
            f"{name:32s} N={one['n_particles']:>6d} dt={one['dt']:.3g}  "
            f"1 thread {one['particle_steps_per_s']:.3e} "
            f"({one['n_sim_time_per_s']:.3g})  "
            f"2 threads {two['particle_steps_per_s']:.3e} "
            f"({two['n_sim_time_per_s']:.3g})  x{gain:.2f}"
        )
    print("particle-steps/s (N x simulated time per wall second)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "bench_examples", "rounds": args.rounds,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), "summary": summary, "raw": raw,
    }, indent=2))  # fmt: skip
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

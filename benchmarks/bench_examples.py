"""Production throughput: shipped examples at their own settings, 1 and 2 threads.

Usage::

    python benchmarks/bench_examples.py [--rounds 2]
    python benchmarks/bench_examples.py --only uniaxial --threads 2 \
        --base-src /tmp/base/src --rounds 2   # this build against another

The engine benchmark (``bench_engine.py``) times a bare fluid at dt = 1e-4.
Production runs differ: the automatic dt is larger (so particles move further
per step, the skin is larger and the list is rebuilt more often), and the
boundary condition, the stress sampling, chains and outputs all run. This
script runs each example below with ``vrheo run --steps S`` in a fresh process
at 1 and then 2 Numba threads, alternating, for ``--rounds`` rounds, and reads
the run's own timer (``results.json``, ``performance``: the stepping loop,
set-up and compilation excluded). It reports particle-steps per second,
simulated time per wall second times N (``N dt steps / s``, the figure that
compares runs at different dt), and the gain of the second thread. With
``--base-src`` each run is repeated with that build's ``src/`` (the two
alternating) and the ratio of the best runs is printed. Writes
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


def run_example(name: str, steps: int, threads: int, src: Path = ROOT / "src") -> dict:
    """One ``vrheo run`` of an example with the build in ``src``; its
    performance record and dt."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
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
        "src": str(src),
    }


def best_of(raw: list[dict], name: str, threads: int, src: str) -> dict:
    """The fastest run of an example at a thread count with one build."""
    return max(
        (
            x
            for x in raw
            if x["example"] == name and x["threads"] == threads and x["src"] == src
        ),
        key=lambda x: x["particle_steps_per_s"],
    )


def main() -> None:
    """Run the rounds, print the table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results" / "bench_examples.json"))
    ap.add_argument("--only", default="", help="examples whose name contains this")
    ap.add_argument("--threads", default="1,2", help="thread counts, e.g. 2")
    ap.add_argument("--base-src", default=None, help="src/ of a build to compare")
    args = ap.parse_args()
    examples = [(n, s) for n, s in EXAMPLES if args.only in n]
    counts = [int(t) for t in args.threads.split(",")]
    srcs = [ROOT / "src"] + ([Path(args.base_src)] if args.base_src else [])
    raw: list[dict] = []
    for r in range(args.rounds):
        for name, steps in examples:
            for threads in counts:
                for src in srcs:
                    raw.append(run_example(name, steps, threads, src))
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    summary: dict = {}
    this = str(ROOT / "src")
    for name, _ in examples:
        if args.base_src:
            for t in counts:
                new = best_of(raw, name, t, this)
                old = best_of(raw, name, t, str(Path(args.base_src)))
                ratio = new["particle_steps_per_s"] / old["particle_steps_per_s"]
                summary[f"{name} ({t} threads)"] = {
                    "this_build": new,
                    "base": old,
                    "this_over_base": ratio,
                }
                print(
                    f"{name:32s} {t} threads: base {old['wall_time_s']:.1f} s "
                    f"({old['particle_steps_per_s']:.3e}), this build "
                    f"{new['wall_time_s']:.1f} s ({new['particle_steps_per_s']:.3e})"
                    f": x{ratio:.2f}"
                )
        if counts != [1, 2]:
            continue
        one, two = best_of(raw, name, 1, this), best_of(raw, name, 2, this)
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
        "base_src": args.base_src,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), "summary": summary, "raw": raw,
    }, indent=2))  # fmt: skip
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

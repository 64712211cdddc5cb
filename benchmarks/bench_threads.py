"""The second thread's gain on the shipped examples, 1 and 2 threads in one process.

Usage::

    python benchmarks/bench_threads.py [--only shear] [--chunks 20]
    python benchmarks/bench_threads.py --breakdown   # where the 2-thread step goes

``bench_examples.py`` times 1 and 2 threads in separate processes, minutes
apart; this host's speed drifts by up to ~30 % between minutes, which moves
the ratio of the two as much as any change of the code. Here each example
(the settings of ``bench_examples.py``: automatic dt, boundary condition,
stress sampling, chains) is built once, in this process, and run past its
equilibration; then 1 and 2 Numba threads (``numba.set_num_threads``)
alternate every ``--chunk`` steps on the one trajectory, ``--chunks`` times
each, so a drift of the host falls on both thread counts alike. The engine is
bitwise the same on any number of threads, so both time the same steps'
work. Prints particle-steps per second at each count and the ratio.

With ``--breakdown`` the same alternation runs a second time under
``cProfile`` and each thread count's step is split into the compiled
kernels (the force and density passes and the list build: the parallel
part) and the rest (the list-rebuild check, the kicks, the boundary
condition, bonds, sampling, Python: mostly serial). cProfile adds its own
cost to the rest, so the split is an upper bound on the serial share.
Writes ``benchmarks/results/bench_threads.json``. Needs 2 Numba threads
(``NUMBA_NUM_THREADS`` unset or >= 2).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import platform
import pstats
import time
import warnings
from pathlib import Path

import numba

from bench_examples import EXAMPLES
from vrheo.experiment.core import Experiment
from vrheo.io.config import load_experiment, override_steps, validate_experiment

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: steps a chunk (a few tenths of a second): 100, the 3D example fewer
CHUNK = {"uniaxial_extension_3d.toml": 4}

#: the compiled passes that run in parallel (cProfile names)
KERNELS = (
    "_forces_plain",
    "forces_whole_box",
    "forces_total",
    "forces_region",
    "forces_grid",
    "forces_grid_total",
    "compute_density",
    "scan_into_chunks",
    "fill_neighbors",
    "kick_drift",
    "final_kick",
)


def build(name: str, chunk: int, chunks: int) -> Experiment:
    """The example with enough steps for the warm-up and the alternation,
    advanced past its equilibration (sampling on)."""
    path = ROOT / "examples" / name
    cfg = load_experiment(path)
    total = 4 * chunk + 2 * chunk * chunks
    # sampling starts at the equilibration (which a trial run shorter than
    # it halves): the timed steps come after it
    steps = 2 * total
    cfg = validate_experiment(override_steps(cfg.model_dump(), steps), path.parent)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exp = Experiment(cfg)
    for t in (1, 2, 1, 2):  # compile and load at both counts
        numba.set_num_threads(t)
        exp.sim.run(chunk)
    start = cfg.measurement.equilibration
    if exp.sim.state.step < start:
        exp.sim.run(start - exp.sim.state.step)
    return exp


def alternate(exp: Experiment, chunk: int, chunks: int, profile: bool) -> dict:
    """Seconds per step at 1 and 2 threads, alternating chunk by chunk (and
    the kernels' share of each when ``profile``)."""
    wall = {1: 0.0, 2: 0.0}
    profs = {1: cProfile.Profile(), 2: cProfile.Profile()}
    for _ in range(chunks):
        for t in (1, 2):
            numba.set_num_threads(t)
            if profile:
                profs[t].enable()
            t0 = time.perf_counter()
            exp.sim.run(chunk)
            wall[t] += time.perf_counter() - t0
            if profile:
                profs[t].disable()
    n = chunk * chunks
    out: dict = {f"s_per_step_{t}": wall[t] / n for t in (1, 2)}
    if profile:
        for t in (1, 2):
            stats = pstats.Stats(profs[t]).stats  # type: ignore[attr-defined]
            each = {name: 0.0 for name in KERNELS}
            for k, v in stats.items():
                if k[2] in each:
                    each[k[2]] += v[2]
            kern = sum(each.values())
            out[f"kernels_s_per_step_{t}"] = kern / n
            out[f"each_kernel_s_per_step_{t}"] = {
                name: v / n for name, v in each.items() if v > 0.0
            }
            out[f"rest_s_per_step_{t}"] = wall[t] / n - kern / n
    return out


def main() -> None:
    """Run each example, print the table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="", help="examples whose name contains this")
    ap.add_argument("--chunks", type=int, default=20, help="chunks per thread count")
    ap.add_argument("--breakdown", action="store_true")
    ap.add_argument("--out", default=str(HERE / "results" / "bench_threads.json"))
    args = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("bench_threads.py needs NUMBA_NUM_THREADS >= 2")
    rows = []
    for name, _ in EXAMPLES:  # the examples of bench_examples.py
        chunk = CHUNK.get(name, 100)
        if args.only not in name:
            continue
        exp = build(name, chunk, args.chunks * (2 if args.breakdown else 1))
        n = exp.sim.state.n
        row = {"example": name, "n_particles": n, "dt": exp.sim.dt, "chunk": chunk}
        row |= alternate(exp, chunk, args.chunks, profile=False)
        gain = row["s_per_step_1"] / row["s_per_step_2"]
        row["second_thread_gain"] = gain
        line = (
            f"{name:28s} N={n:>6d}  1 thread {n / row['s_per_step_1']:.3e}  "
            f"2 threads {n / row['s_per_step_2']:.3e} particle-steps/s  x{gain:.3f}"
        )
        if args.breakdown:
            prof = alternate(exp, chunk, args.chunks, profile=True)
            row["profiled"] = prof
            k1, k2 = prof["kernels_s_per_step_1"], prof["kernels_s_per_step_2"]
            r1, r2 = prof["rest_s_per_step_1"], prof["rest_s_per_step_2"]
            line += (
                f"\n{'':28s} kernels {k1 * 1e3:.3f} -> {k2 * 1e3:.3f} ms "
                f"(x{k1 / k2:.2f}), rest {r1 * 1e3:.3f} -> {r2 * 1e3:.3f} ms "
                f"({r2 / (k2 + r2):.0%} of the 2-thread step)"
            )
        print(line, flush=True)
        rows.append(row)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "benchmark": "bench_threads",
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "chunks": args.chunks,
        "rows": rows,
        "machine": {
            "platform": platform.platform(),
            "numba": numba.__version__,
            "threading_layer": numba.threading_layer(),
        },
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""Channel start-up with vrheo micro cells as the stress (heterogeneous
multiscale method, docs/coupling.md).

A 2D channel of width H = 10 between walls at rest, driven by a body force
g = 2.5 from rest, discretised on 8 faces; each face is a micro cell of the
paper fluid (3136 particles, the Quickstart cell) that receives the local
shear rate du/dy and returns sigma_xy. The result is compared with the
analytic start-up series and the steady Poiseuille profile for the fluid's
own viscosity (1.041 x the input eta: docs/validation.md).

    python examples/hmm_channel.py --quick          # under a minute, 4 faces
    python examples/hmm_channel.py --workers 2      # the full run

Writes OUT/hmm_channel.json (the history and the comparison) and
OUT/hmm_channel.png (velocity profiles against time). The recorded full run
(docs/records/hmm_channel_newtonian.json) spent 3750 s in its cells, 63
minutes on one shared core; two workers share the cells between them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from vrheo.coupling import MicroCell, poiseuille_startup
from vrheo.coupling.study import ChannelSpec, analyse_channel, run_channel_hmm

#: the paper fluid's own viscosity over its input (docs/validation.md)
ETA_OVER_INPUT = 1.041


def make_cell(seed: int = 1, rate: float = 4.0) -> MicroCell:
    """The Quickstart cell (core 6h, shell 2h, buffer 2h), reference rate 4."""
    return MicroCell.from_parts(
        fluid={"rho0": 1.0, "c": 80.0, "eta": 3.0, "kT": 1.0, "h_over_dx": 4.0},
        geometry={"dim": 2, "l": [4.8], "l_bc": 1.6, "l_0": 1.6, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": rate, "N_u": 10},
        run={"seed": seed, "threads": 1},
        measurement={"sample_every": 5, "bins": 1},
    )


def spec_for(quick: bool, table: float | None) -> ChannelSpec:
    """The full run, or a one-minute version (4 faces, 6 macro steps)."""
    if quick:
        return ChannelSpec(
            n_faces=4, dt=0.5, t_end=3.0, t_steady=2.0, duration=0.1,
            relax=0.1, table_tolerance=table, table_entries=8,
        )  # fmt: skip
    return ChannelSpec(table_tolerance=table)


def plot(run: dict, ana: dict, path: Path) -> None:
    """Velocity profiles at a few times against the analytic series."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec, hist = run["spec"], run["history"]
    nodes = run["nodes"]
    nu = ana["eta"] / run["rho"]
    fig, ax = plt.subplots(figsize=(6, 4))
    t = hist["time"]
    # times spread over the start-up (log-spaced) and the last one
    want = np.r_[np.geomspace(max(t[0], t[-1] / 64), t[-1] / 2, 5), t[-1]]
    picks = np.unique([int(np.argmin(np.abs(t - w))) for w in want])
    y = np.linspace(0, spec["H"], 200)
    for k, c in zip(
        picks, plt.cm.viridis(np.linspace(0, 0.9, len(picks))), strict=True
    ):
        ax.plot(nodes, hist["u"][k], "o", color=c, label=f"t = {t[k]:.1f}")
        ax.plot(y, poiseuille_startup(y, t[k], spec["H"], spec["g"], nu), "-", color=c)
    ax.errorbar(nodes, ana["u_steady"], ana["u_steady_error"], fmt="k+",
                label="steady mean")  # fmt: skip
    ax.set_xlabel("y")
    ax.set_ylabel("u_x")
    ax.set_title("HMM channel start-up (points) and analytic series (lines)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the one-minute version")
    ap.add_argument(
        "--workers", type=int, default=0, help="cells on a local Dask cluster of N"
    )
    ap.add_argument(
        "--table", type=float, default=None, help="a NewtonianTable of this tolerance"
    )
    ap.add_argument("--out", default="hmm_channel_out")
    ap.add_argument("--replot", action="store_true", help="redraw OUT's figure")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        rec = json.loads((out / "hmm_channel.json").read_text())
        run = {**rec, "history": {k: np.asarray(v) for k, v in rec["history"].items()}}
        run["nodes"] = np.asarray(rec["nodes"])
        ana = {k: np.asarray(v) if isinstance(v, list) else v
               for k, v in rec["analysis"].items()}  # fmt: skip
        plot(run, ana, out / "hmm_channel.png")
        return 0
    spec = spec_for(args.quick, args.table)
    run = run_channel_hmm(
        make_cell(), spec,
        pool_folder=out / "cells" if args.workers else None,
        n_workers=args.workers or None,
    )  # fmt: skip
    ana = analyse_channel(run, ETA_OVER_INPUT * 3.0)
    record = {k: v for k, v in run.items() if k != "history"}
    record["history"] = {k: np.asarray(v).tolist() for k, v in run["history"].items()}
    record["analysis"] = {
        k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in ana.items()
    }
    for k in ("nodes", "faces"):
        record[k] = np.asarray(run[k]).tolist()
    (out / "hmm_channel.json").write_text(json.dumps(record, indent=1, default=float))
    plot(run, ana, out / "hmm_channel.png")
    print(
        f"centre-line u / Poiseuille = {ana['centre_ratio']:.4f} "
        f"+- {ana['centre_ratio_error']:.4f}; start-up max deviation "
        f"{ana['startup_max_deviation']:.3f} of u_c; {run['micro_calls']} micro "
        f"calls, {run['cell_seconds']:.0f} cell-s, {run['wall_seconds']:.0f} s wall"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A FENE tetramer melt in the channel start-up: HMM against a direct particle
simulation (docs/coupling.md, "The melt").

Every particle of the paper's SDPD fluid is a bead of a FENE tetramer (N = 4,
k = 25 kT / lambda_max^2, lambda_max = 1.5 h; eta_0 about 6.1, docs/validation.md
"Melts under simple shear"), dt = 5e-4. The channel: H = 10, g = 3.66 (wall
shear rate about 3), from rest.

* HMM: 8 faces, one melt cell each (the Quickstart cell with chains, 3136
  particles), macro dt = 0.1 = the micro duration of every call, so that the
  chains live through the material points' history;
* direct: a reverse Poiseuille box 4.8 x 2H of the same melt (2400
  particles), whose halves are the channel (the velocity vanishes on y = 0
  and y = H by symmetry), replicas with different seeds.

    python examples/hmm_melt_channel.py --part hmm --out OUT      # ~31 min, one core
    python examples/hmm_melt_channel.py --part direct --out OUT   # ~2.3 min per replica
    python examples/hmm_melt_channel.py --part compare --out OUT  # the table and figure
    python examples/hmm_melt_channel.py --part cell-check --out OUT  # ~5 min: the
        # cell's viscosity at rate 3 with the whole core and 1h inside its edges
    python examples/hmm_melt_channel.py --quick --out OUT         # all, ~1 minute

(The recorded run, docs/records/hmm_channel_melt.json: 1877 s in the HMM
cells, 131-143 s per direct replica.)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from vrheo.coupling import MicroCell
from vrheo.coupling.study import (
    ChannelSpec,
    bin_average_parabola,
    run_channel_direct,
    run_channel_hmm,
)

FLUID = {
    "rho0": 1.0,
    "c": 80.0,
    "eta": 3.0,
    "kT": 1.0,
    "chains": {"N": 4, "phi_p": 1.0},
}
DT = 5e-4
H, G = 10.0, 3.66


def make_cell(seed: int = 1) -> MicroCell:
    """The melt cell: Quickstart geometry with tetramers, reference rate 4."""
    return MicroCell.from_parts(
        fluid=FLUID,
        geometry={"dim": 2, "l": [4.8], "l_bc": 1.6, "l_0": 1.6, "dx": 0.2},
        flow={"preset": "simple_shear", "gamma_dot": 4.0, "N_u": 10},
        run={"seed": seed, "threads": 1, "dt": DT},
        measurement={"sample_every": 5, "bins": 1},
    )


def spec_for(quick: bool) -> ChannelSpec:
    if quick:
        return ChannelSpec(H=H, g=G, n_faces=4, dt=0.25, t_end=1.0, t_steady=0.5,
                           duration=0.25, discard=0.0, relax=0.05, seed=11)  # fmt: skip
    return ChannelSpec(H=H, g=G, n_faces=8, dt=0.1, t_end=20.0, t_steady=10.0,
                       duration=0.1, discard=0.0, relax=1.0, seed=11)  # fmt: skip


def part_hmm(out: Path, quick: bool) -> None:
    run = run_channel_hmm(make_cell(), spec_for(quick))
    rec = {k: v for k, v in run.items() if k != "history"}
    rec["history"] = {k: np.asarray(v).tolist() for k, v in run["history"].items()}
    for k in ("nodes", "faces"):
        rec[k] = np.asarray(run[k]).tolist()
    (out / "hmm.json").write_text(json.dumps(rec, default=float))


def part_cell_check(out: Path, quick: bool, chain_mode: str | None = None) -> None:
    """One melt cell in steady shear at rate 3, whole core against a core
    measured 1h inside its edges (measurement.core_margin = 0.8), with the
    centre-of-mass reset of chains in the shell and with the bead reset
    (``chain_mode``: one of them; default both): the bead reset deforms the
    chains near the shell (compare Lees-Edwards, 6.08 +- 0.09 at this rate)."""
    import warnings

    rows = []
    modes = [chain_mode] if chain_mode else ["centre_of_mass", "beads"]
    for mode, margin in [(m, c) for m in modes for c in (0.0, 0.8)]:
        cell = MicroCell.from_parts(
            fluid=FLUID,
            geometry={"dim": 2, "l": [4.8], "l_bc": 1.6, "l_0": 1.6, "dx": 0.2},
            flow={
                "preset": "simple_shear",
                "gamma_dot": 4.0,
                "N_u": 10,
                "chain_imposition": mode,
            },
            run={"seed": 21, "threads": 1, "dt": DT},
            measurement={"sample_every": 5, "bins": 1, "core_margin": margin},
        )
        L = np.array([[0.0, 3.0], [0.0, 0.0]])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cell.advance(L, 0.05 if quick else 1.0)
            r = cell.advance(L, 0.1 if quick else 8.0)
        eta, err = r.stress[0, 1] / 3.0, r.stress_error[0, 1] / 3.0
        rows.append({"chain_imposition": mode, "core_margin": margin,
                     "eta": float(eta), "error": float(err),
                     "n_eff": float(r.n_eff)})  # fmt: skip
        print(rows[-1], flush=True)
    name = f"cell_check_{chain_mode}.json" if chain_mode else "cell_check.json"
    (out / name).write_text(json.dumps(rows, indent=1))


def part_direct(out: Path, quick: bool, replicas: int) -> None:
    spec = spec_for(quick)
    runs = []
    for r in range(replicas):
        sections = {"fluid": FLUID, "geometry": {"dim": 2, "dx": 0.2},
                    "run": {"seed": 100 + r, "threads": 1, "dt": DT}}  # fmt: skip
        d = run_channel_direct(sections, H, G, spec.t_end, record_every=spec.dt)
        runs.append({k: np.asarray(v).tolist() for k, v in d.items()})
    (out / "direct.json").write_text(json.dumps(runs, default=float))


def centre_line(u: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Centre-line velocity from the two central slabs (parabola-corrected)."""
    k = centres.size // 2
    f = bin_average_parabola(centres, H)
    return 0.5 * (u[..., k - 1] / f[k - 1] + u[..., k] / f[k])


def compare(out: Path) -> dict:
    """HMM and direct centre-line velocities against time, and the steady means."""
    from vrheo.measure.statistics import mean_with_error

    hmm = json.loads((out / "hmm.json").read_text())
    direct = json.loads((out / "direct.json").read_text())
    spec = hmm["spec"]
    t_h = np.asarray(hmm["history"]["time"])
    u_h = np.asarray(hmm["history"]["u"])[:, len(hmm["nodes"]) // 2]
    t_d = np.asarray(direct[0]["time"])
    cen = np.asarray(direct[0]["centres"])
    u_d = np.array([centre_line(np.asarray(d["u"]), cen) for d in direct])
    d_mean = u_d.mean(axis=0)
    d_err = (
        u_d.std(axis=0, ddof=1) / np.sqrt(len(direct))
        if len(direct) > 1
        else 0 * d_mean
    )
    h_at = np.interp(t_d, t_h, u_h)
    steady_h = t_h >= spec["t_steady"]
    steady_d = t_d >= spec["t_steady"]
    mh = mean_with_error(u_h[steady_h], equilibrate=False)
    per_rep = u_d[:, steady_d].mean(axis=1)
    md = (
        (per_rep.mean(), per_rep.std(ddof=1) / np.sqrt(per_rep.size))
        if per_rep.size > 1
        else (per_rep.mean(), float("nan"))
    )
    res = {
        "hmm_centre_steady": [mh.mean, mh.sem],
        "direct_centre_steady": [float(md[0]), float(md[1])],
        "ratio": mh.mean / md[0],
        "ratio_error": float(np.hypot(mh.sem / md[0], mh.mean * md[1] / md[0] ** 2)),
        "startup_max_deviation": float(
            np.max(np.abs(h_at - d_mean)[~steady_d]) / md[0]
        ),
        "startup_rms_deviation": float(
            np.sqrt(np.mean(((h_at - d_mean)[~steady_d]) ** 2)) / md[0]
        ),
        "hmm_cell_seconds": hmm["cell_seconds"],
        "hmm_micro_calls": hmm["micro_calls"],
        "direct_cpu_seconds": [d["cpu_seconds"] for d in direct],
        "direct_particles": direct[0]["particles"],
        "cell_particles": hmm["cell_particles"],
        "time": t_d.tolist(),
        "direct_centre": d_mean.tolist(),
        "direct_centre_error": d_err.tolist(),
        "hmm_centre": h_at.tolist(),
    }
    res.update(model_route(hmm, t_d))
    fit = res.pop("_fit", None)
    if fit is not None:  # the fitted model as files a continuum solver reads
        from vrheo.coupling import write_json, write_openfoam

        write_json(fit, out / "cross_fit.json")
        write_openfoam(fit, out / "openfoam_case", rho=hmm["rho"])
    (out / "compare.json").write_text(json.dumps(res, indent=1, default=float))
    plot(res, out / "hmm_melt_channel.png")
    return res


def model_route(hmm: dict, t_d: np.ndarray) -> dict:
    """The sequential route beside HMM: a Cross model fitted to the cells'
    steady responses (each face's mean sigma_xy over its mean rate), and the
    same channel run on it."""
    import warnings

    from vrheo.coupling import ChannelFlow, ModelStress, fit_flow_curve
    from vrheo.measure.statistics import mean_with_error

    spec, hist = hmm["spec"], hmm["history"]
    u = np.asarray(hist["u"])
    dy = spec["H"] / spec["n_faces"]
    # the rates each macro step handed the cells: from the velocities before it
    rates = np.diff(np.vstack([np.zeros(u.shape[1]), u[:-1]]), axis=1) / dy
    shear = np.asarray(hist["shear"])
    steady = np.asarray(hist["time"]) >= spec["t_steady"]
    x, y, e = [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for j in range(shear.shape[1]):
            r = rates[steady, j].mean()
            m = mean_with_error(shear[steady, j], equilibrate=False)
            x.append(abs(r))
            y.append(m.mean / r)
            e.append(m.sem / abs(r))
        try:
            fit = fit_flow_curve(x, y, e, model="cross")
        except Exception as exc:  # too few or too flat points for four parameters
            return {"model_fit": f"failed: {type(exc).__name__}: {exc}"}
    ch = ChannelFlow(spec["H"], spec["n_faces"], hmm["rho"], spec["g"], spec["dt"])
    h = ch.run(ModelStress(fit.model.shear_stress), spec["t_end"])
    mid = len(hmm["nodes"]) // 2
    return {
        "model_fit": {"parameters": fit.parameters(), "quality": fit.quality()},
        "model_centre": np.interp(t_d, h["time"], h["u"][:, mid]).tolist(),
        "_fit": fit,
    }


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    t = np.asarray(res["time"])
    ax.errorbar(t, res["direct_centre"], res["direct_centre_error"], fmt=".",
                label="direct (reverse Poiseuille box)")  # fmt: skip
    ax.plot(t, res["hmm_centre"], "-", label="HMM (8 melt cells)")
    if "model_centre" in res:
        ax.plot(t, res["model_centre"], "--", label="channel on the fitted Cross model")
    ax.set_xlabel("t")
    ax.set_ylabel("centre-line velocity")
    ax.set_title("FENE N = 4 melt, channel start-up")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--part", choices=("hmm", "direct", "compare", "cell-check"), default=None
    )
    ap.add_argument("--quick", action="store_true", help="all parts, ~1 minute")
    ap.add_argument("--replicas", type=int, default=4)
    ap.add_argument("--out", default="hmm_melt_out")
    ap.add_argument(
        "--chain-imposition", choices=("centre_of_mass", "beads"), default=None,
        help="cell-check: one shell reset of chains (default: both)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = ["hmm", "direct", "compare"] if args.part is None else [args.part]
    for p in parts:
        if p == "hmm":
            part_hmm(out, args.quick)
        elif p == "cell-check":
            part_cell_check(out, args.quick, args.chain_imposition)
        elif p == "direct":
            part_direct(out, args.quick, 2 if args.quick else args.replicas)
        else:
            r = compare(out)
            print(
                f"steady centre line: HMM {r['hmm_centre_steady'][0]:.3f} +- "
                f"{r['hmm_centre_steady'][1]:.3f}, direct "
                f"{r['direct_centre_steady'][0]:.3f} +- "
                f"{r['direct_centre_steady'][1]:.3f}"
                f" (ratio {r['ratio']:.3f} +- {r['ratio_error']:.3f}); start-up max "
                f"deviation {r['startup_max_deviation']:.3f} of u_c; cost: HMM "
                f"{r['hmm_cell_seconds']:.0f} cell-s, direct "
                f"{np.mean(r['direct_cpu_seconds']):.0f} s per replica"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())

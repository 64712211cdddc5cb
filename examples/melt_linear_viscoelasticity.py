r"""Linear viscoelasticity of a FENE tetramer melt three ways: Green-Kubo at
equilibrium, oscillatory shear (SAOS) and creep, against Lees-Edwards steady
shear (docs/validation.md, "Melts: Green-Kubo, SAOS and creep").

The melt: every particle of the paper's SDPD fluid (rho0 = 1, c = 80,
eta = 3, kT = 1, dx = 0.2, h = 0.8) is a bead of a FENE tetramer (N = 4,
lambda_max = 3 h = 2.4, k = 25 kT / lambda_max^2; end-to-end relaxation time
tau_R = 2.33), in an 8 x 8 periodic box (1600 particles), dt = 5e-4: the
system of the melts' Lees-Edwards flow curve (eta = 14.47 +- 0.35 at
gamma_dot = 0.3, 13.03 +- 0.20 at 1).

* ``green-kubo``: no flow; the whole-box stress of every step into
  multiple-tau correlators, one per block; the blocks' G(t) are saved after
  every block (``gk_seed<K>.npz``), so a run stopped early keeps what it did.
* ``saos``: Lees-Edwards oscillatory shear with the homogeneous drive at
  ``--omega`` (the strain amplitude is 0.5 up to omega = 2, 0.2 above, so
  that the box edges stay below Mach 0.1); G', G'' over the cycles after the
  first.
* ``saos-bc``: the same oscillation driven through the shell of the
  boundary-condition cell only (core 4.8, 3136 particles): where the
  boundary-driven moduli leave the homogeneous ones is the end of the window
  of boundary driving for this melt.
* ``steady``: Lees-Edwards steady shear at ``--gamma-dot`` (the reference of
  the creep point).
* ``creep``: Lees-Edwards creep at a set stress ``--stress`` (the homogeneous
  drive; the controller's response time 4, above the chains' stress
  relaxation time tau_R/2 ~ 1.2); the settled rate.
* ``compare``: every record of ``--out`` into one table, JSON and figure.

    python examples/melt_linear_viscoelasticity.py --part green-kubo --seed 1 \
        --steps 2340000 --blocks 13
    python examples/melt_linear_viscoelasticity.py --part saos --omega 1
    python examples/melt_linear_viscoelasticity.py --part saos-bc --omega 2
    python examples/melt_linear_viscoelasticity.py --part steady --gamma-dot 1
    python examples/melt_linear_viscoelasticity.py --part creep --stress 13.03
    python examples/melt_linear_viscoelasticity.py --part compare
    python examples/melt_linear_viscoelasticity.py --quick   # every part, ~1 minute
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from vrheo.experiment import Experiment
from vrheo.extras import available

FLUID = {
    "rho0": 1.0,
    "c": 80.0,
    "eta": 3.0,
    "kT": 1.0,
    "chains": {"N": 4, "phi_p": 1.0, "lambda_max": 2.4},
}
DT = 5e-4
TAU_R = 2.33  # end-to-end relaxation time at rest (docs/validation.md)
#: rest before any measurement: ~4 tau_R, for the lattice-walk chains to relax
REST_STEPS = 20000
#: longest Green-Kubo lag [time] and the reported upper limit of the integral
MAX_LAG, T_CUT = 8.0, 6.0


def geometry(quick: bool) -> dict[str, Any]:
    return {"dim": 2, "l": 4.0 if quick else 8.0, "dx": 0.2}


def shear(method_rate: float) -> dict[str, Any]:
    return {
        "preset": "simple_shear",
        "gamma_dot": method_rate,
        "method": "lees_edwards",
    }


def quiet_results(exp: Experiment) -> dict[str, Any]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return exp.results(include_performance=False)


def value(res: dict[str, Any], key: str) -> list[float]:
    return [float(res[key]["value"]), float(res[key]["error"])]


# -- Green-Kubo -------------------------------------------------------------------
def part_green_kubo(out: Path, seed: int, steps: int, blocks: int, quick: bool) -> None:
    """Equilibrium run; after every completed block the blocks' G(t) so far
    are written to ``gk_seed<seed>.npz`` (t, G (blocks, lags), and each
    shear channel's share, G_channels (blocks, lags, channels): in 2D
    (sigma_xx - sigma_yy) / 2 twice, then sqrt(2) sigma_xy)."""
    rest = 2000 if quick else REST_STEPS
    exp = Experiment.from_parts(
        fluid=FLUID,
        geometry=geometry(quick),
        run={"steps": rest + steps, "dt": DT, "seed": seed, "threads": 1},
        measurement={
            "equilibration": rest,
            "sample_every": 1000,
            "green_kubo": True,
            "green_kubo_blocks": blocks,
            "green_kubo_max_lag": 0.5 if quick else MAX_LAG,
        },
        output={"report": False},
    )
    gk = exp.green_kubo
    assert gk is not None
    for b in range(1, blocks + 1):
        exp.run_to(rest + b * gk.block_steps)
        t, G_ch = gk.modulus_blocks(FLUID["kT"], DT, by_channel=True)
        np.savez(out / f"gk_seed{seed}.npz", t=t, G=G_ch.sum(axis=2), G_channels=G_ch,
                 n_particles=exp.sim.state.n, volume=gk.volume,
                 steps_done=exp.sim.state.step)  # fmt: skip
        print(f"green-kubo seed {seed}: block {b}/{blocks}", flush=True)


# -- SAOS, steady, creep ----------------------------------------------------------
def strain_amplitude(omega: float) -> float:
    """0.5 up to omega = 2, 0.2 above (edge speed gamma_0 omega L/2 < 0.1 c)."""
    return 0.5 if omega <= 2.0 else 0.2


#: the boundary-condition cell of the window measurement: the Quickstart cell
#: (core 6 h, shell 2 h, buffer 2 h, 3136 particles), N_u = 10
BC_CELL = {"dim": 2, "l": 4.8, "l_bc": 1.6, "l_0": 1.6, "dx": 0.2}


def part_saos(
    out: Path, omega: float, cycles: float, seed: int, quick: bool,
    boundary: bool = False,
) -> None:  # fmt: skip
    """SAOS at ``omega``: Lees-Edwards with the homogeneous drive, or
    (``boundary``) driven by the shell of the boundary-condition cell only,
    the core reached by momentum diffusion (the window of boundary driving)."""
    g0 = strain_amplitude(omega)
    protocol = {
        "kind": "oscillatory",
        "omega": omega,
        "strain_amplitude": g0,
        "cycles": cycles,
        "skip_cycles": 1,
    }
    if boundary:
        geom = {**BC_CELL, "l": 3.2} if quick else BC_CELL
        flow = {"preset": "simple_shear", "gamma_dot": g0 * omega, "N_u": 10}
    else:
        geom, flow = geometry(quick), shear(g0 * omega)
        protocol["drive"] = "homogeneous"
    exp = Experiment.from_parts(
        fluid=FLUID,
        geometry=geom,
        flow=flow,
        protocol=protocol,
        run={"dt": DT, "seed": seed, "threads": 1},
        measurement={"equilibration": 200 if quick else REST_STEPS, "sample_every": 5},
        output={"report": False},
    )
    exp.run_to()
    res = quiet_results(exp)
    rec = {
        "omega": omega,
        "strain_amplitude": g0,
        "cycles": cycles,
        "seed": seed,
        "drive": "boundary" if boundary else "homogeneous",
        **{k: value(res, k) for k in ("G_prime", "G_double_prime", "I3_over_I1")},
    }
    if boundary:
        rec["penetration_over_core"] = float(res["penetration_over_core"]["value"])
    name = f"saos_bc_omega{omega:g}" if boundary else f"saos_omega{omega:g}"
    (out / f"{name}.json").write_text(json.dumps(rec, indent=1))
    print(json.dumps(rec))


def part_steady(
    out: Path, gamma_dot: float, steps: int, seed: int, quick: bool
) -> None:
    exp = Experiment.from_parts(
        fluid=FLUID,
        geometry=geometry(quick),
        flow=shear(gamma_dot),
        run={"steps": steps, "dt": DT, "seed": seed, "threads": 1},
        measurement={
            "equilibration": 200 if quick else REST_STEPS,
            "sample_every": 10,
            "bins": 1,
        },
        output={"report": False},
    )
    exp.run_to()
    res = quiet_results(exp)
    rec = {"gamma_dot": gamma_dot, "steps": steps, "seed": seed,
           "eta": value(res, "eta_s"),
           "eta_bonded": value(res, "eta_bonded")}  # fmt: skip
    (out / f"steady_rate{gamma_dot:g}.json").write_text(json.dumps(rec, indent=1))
    print(json.dumps(rec))


def part_creep(out: Path, stress: float, guess: float, steps: int, seed: int,
               quick: bool) -> None:  # fmt: skip
    """Creep from a first guess of the rate ``guess`` (the flow table's rate)."""
    exp = Experiment.from_parts(
        fluid=FLUID,
        geometry=geometry(quick),
        flow=shear(guess),
        protocol={
            "kind": "creep",
            "stress": stress,
            "response_time": 4.0,
            "drive": "homogeneous",
        },
        run={"steps": steps, "dt": DT, "seed": seed, "threads": 1},
        measurement={
            "equilibration": 200 if quick else 3 * REST_STEPS,
            "sample_every": 5,
            "bins": 1,
        },
        output={"report": False},
    )
    exp.run_to()
    res = quiet_results(exp)
    rec = {"stress": stress, "guess": guess, "steps": steps, "seed": seed,
           **{k: value(res, k) for k in ("creep_rate", "creep_viscosity")}}  # fmt: skip
    (out / f"creep_stress{stress:g}.json").write_text(json.dumps(rec, indent=1))
    print(json.dumps(rec))


# -- compare ----------------------------------------------------------------------
#: the Lees-Edwards flow curve of this melt in this box (docs/validation.md,
#: "lambda_max = 3 h"): gamma_dot -> (eta, error)
LE_FLOW_CURVE = {0.3: (14.47, 0.35), 1.0: (13.03, 0.20), 3.0: (11.56, 0.16)}


def mean_sem(x: np.ndarray) -> list[float]:
    """Mean and standard error over axis 0 (independent blocks)."""
    x = np.asarray(x, dtype=np.float64)
    return [float(x.mean(axis=0)), float(x.std(axis=0, ddof=1) / math.sqrt(len(x)))]


def load_green_kubo(out: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Every seed's complete blocks: (t, G (blocks, lags), files)."""
    files = sorted(out.glob("gk_seed*.npz"))
    ts, Gs = [], []
    for f in files:
        d = np.load(f)
        ts.append(d["t"])
        Gs.append(d["G"])
    if not files:
        raise SystemExit(f"no gk_seed*.npz in {out}")
    n = min(len(t) for t in ts)
    return ts[0][:n], np.concatenate([G[:, :n] for G in Gs]), [f.name for f in files]


def green_kubo_summary(t: np.ndarray, G: np.ndarray, omegas: list[float]) -> dict:
    """eta_0 (the running integral at T_CUT and at other limits), G*(omega)
    at ``omegas`` and on a grid, each as block mean and error."""
    from vrheo.measure.green_kubo import complex_modulus, viscosity_integral

    run = viscosity_integral(t, G)
    at = {}
    for tc in (0.05, 0.5, 1.0, 2.0, 4.0, 6.0, 8.0):
        k = min(int(np.searchsorted(t, tc)), t.size - 1)
        at[f"{t[k]:.3g}"] = mean_sem(run[:, k])
    t_cut = min(T_CUT, float(t[-1]))
    grid = np.geomspace(0.1, 100.0, 40)
    Gp, Gpp = complex_modulus(t, G, grid, t_cut)
    Sp, Spp = complex_modulus(t, G, np.asarray(omegas, dtype=np.float64), t_cut)
    k = min(int(np.searchsorted(t, t_cut)), t.size - 1)
    return {
        "blocks": int(G.shape[0]),
        "t_cut": t_cut,
        "eta_0": mean_sem(run[:, k]),
        "eta_running_at": at,
        "lag_time": t.tolist(),
        "G": [
            np.mean(G, axis=0).tolist(),
            (G.std(0, ddof=1) / math.sqrt(len(G))).tolist(),
        ],
        "eta_running": [
            run.mean(0).tolist(),
            (run.std(0, ddof=1) / math.sqrt(len(G))).tolist(),
        ],
        "omega_grid": grid.tolist(),
        "G_prime_grid": [
            Gp.mean(0).tolist(),
            (Gp.std(0, ddof=1) / math.sqrt(len(G))).tolist(),
        ],
        "G_double_prime_grid": [
            Gpp.mean(0).tolist(),
            (Gpp.std(0, ddof=1) / math.sqrt(len(G))).tolist(),
        ],
        "at_saos": {
            f"{w:g}": {
                "G_prime": mean_sem(Sp[:, i]),
                "G_double_prime": mean_sem(Spp[:, i]),
            }
            for i, w in enumerate(omegas)
        },
    }


def green_kubo_by_channel(out: Path, t: np.ndarray) -> dict | None:
    """eta_0 from the normal-stress channel and from the shear-stress
    channel apart (2D), where every file of ``out`` has ``G_channels``.

    In an isotropic fluid ((sigma_xx - sigma_yy) / 2 and sigma_xy have the
    same autocorrelation) each carries half of G: twice either integral is an
    estimate of eta_0 on its own, and the two must agree within their errors.
    """
    from vrheo.measure.green_kubo import viscosity_integral

    parts = []
    for f in sorted(out.glob("gk_seed*.npz")):
        d = np.load(f)
        if "G_channels" not in d or d["G_channels"].shape[2] != 3:
            return None
        parts.append(d["G_channels"][:, : t.size])
    Gc = np.concatenate(parts)
    k = min(int(np.searchsorted(t, min(T_CUT, float(t[-1])))), t.size - 1)
    normal = 2.0 * viscosity_integral(t, Gc[:, :, 0] + Gc[:, :, 1])[:, k]
    shear = 2.0 * viscosity_integral(t, Gc[:, :, 2])[:, k]
    a, b = mean_sem(normal), mean_sem(shear)
    return {
        "normal_stress_channel": a,
        "shear_stress_channel": b,
        "z_difference": z_score(a, b),
        "per_block": {"normal": normal.tolist(), "shear": shear.tolist()},
    }


def z_score(a: list[float], b: list[float]) -> float:
    return (a[0] - b[0]) / math.hypot(a[1], b[1])


def flow_curve_rate(stress: float, steady: dict | None) -> list[float]:
    """The rate the steady flow curve gives for ``stress``: the local power
    law through the measured steady point (or the recorded gamma_dot = 1
    point) with the recorded slope n = d ln sigma / d ln gamma_dot between
    gamma_dot = 0.3 and 3; the error from the point's error (over n)."""
    (e03, _), (e3, _) = LE_FLOW_CURVE[0.3], LE_FLOW_CURVE[3.0]
    n = 1.0 + math.log(e3 / e03) / math.log(10.0)
    gd, (eta, err) = (
        (1.0, LE_FLOW_CURVE[1.0])
        if steady is None
        else (steady["gamma_dot"], steady["eta"])
    )
    sigma = eta * gd
    rate = gd * (stress / sigma) ** (1.0 / n)
    return [rate, rate * (err / eta) / n, n]


def part_compare(out: Path, record: Path | None, figure: Path | None) -> dict:
    saos = [json.loads(f.read_text()) for f in sorted(out.glob("saos_omega*.json"))]
    saos_bc = [
        json.loads(f.read_text()) for f in sorted(out.glob("saos_bc_omega*.json"))
    ]
    saos.sort(key=lambda r: r["omega"])
    t, G, files = load_green_kubo(out)
    gk = green_kubo_summary(t, G, [r["omega"] for r in saos])
    gk["files"] = files
    split = green_kubo_by_channel(out, t)
    if split is not None:
        gk["eta_0_by_channel"] = split
    le = LE_FLOW_CURVE[0.3]
    eta0 = gk["eta_0"]
    rows = {
        "green_kubo_vs_lees_edwards": {
            "eta_0_green_kubo": eta0,
            "eta_lees_edwards_0.3": list(le),
            "ratio": [
                eta0[0] / le[0],
                eta0[0] / le[0] * math.hypot(eta0[1] / eta0[0], le[1] / le[0]),
            ],
            "z": z_score(eta0, list(le)),
            "target": "within 10 %",
        }
    }
    cmp = []
    for r in saos:
        g = gk["at_saos"][f"{r['omega']:g}"]
        cmp.append(
            {
                "omega": r["omega"],
                "strain_amplitude": r["strain_amplitude"],
                "G_prime_saos": r["G_prime"],
                "G_prime_gk": g["G_prime"],
                "z_G_prime": z_score(r["G_prime"], g["G_prime"]),
                "G_double_prime_saos": r["G_double_prime"],
                "G_double_prime_gk": g["G_double_prime"],
                "z_G_double_prime": z_score(r["G_double_prime"], g["G_double_prime"]),
                "I3_over_I1": r["I3_over_I1"],
            }
        )
    rows["saos_vs_green_kubo"] = cmp
    rows["window"] = window(saos_bc, saos, eta0[0])
    steady_f = sorted(out.glob("steady_rate*.json"))
    steady = json.loads(steady_f[0].read_text()) if steady_f else None
    creeps = [json.loads(f.read_text()) for f in sorted(out.glob("creep_stress*.json"))]
    rows["steady"] = steady
    rows["creep"] = []
    for c in creeps:
        ref = flow_curve_rate(c["stress"], steady)
        rows["creep"].append(
            {
                **c,
                "flow_curve_rate": ref[:2],
                "flow_curve_slope_n": ref[2],
                "ratio": c["creep_rate"][0] / ref[0],
                "z": z_score(c["creep_rate"], ref[:2]),
            }
        )
    rows["crossover"] = crossover(gk)
    rec = {"green_kubo": gk, **rows, "tau_R": TAU_R}
    print(json.dumps({k: v for k, v in rows.items()}, indent=1))
    if record is not None:
        record.write_text(json.dumps(rec, indent=1) + "\n")
    if figure is not None:
        draw(rec, figure)
    return rec


def window(saos_bc: list[dict], saos: list[dict], eta_0: float) -> list[dict]:
    """Boundary-driven against homogeneous moduli at each frequency, with the
    melt's penetration depth ``sqrt(2 nu/omega)``, ``nu = eta_0/rho0``, over
    the core edge."""
    le = {r["omega"]: r for r in saos}
    rows = []
    for r in sorted(saos_bc, key=lambda r: r["omega"]):
        w = r["omega"]
        # a short Green-Kubo run's eta_0 can come out negative (--quick): no depth
        delta = (
            math.sqrt(2.0 * eta_0 / FLUID["rho0"] / w) / BC_CELL["l"]
            if eta_0 > 0.0
            else None
        )
        row = {
            "omega": w,
            "penetration_over_core": delta,
            "G_prime_bc": r["G_prime"],
            "G_double_prime_bc": r["G_double_prime"],
        }
        if w in le:
            for k in ("G_prime", "G_double_prime"):
                a, b = r[k], le[w][k]
                row[f"{k}_ratio"] = a[0] / b[0]
                row[f"z_{k}"] = z_score(a, b)
        rows.append(row)
    return rows


def crossover(gk: dict) -> dict:
    """Where G' = G'' on the Green-Kubo grid (None if they do not cross),
    and the largest G'/G''."""
    w = np.asarray(gk["omega_grid"])
    Gp, Gpp = (
        np.asarray(gk["G_prime_grid"][0]),
        np.asarray(gk["G_double_prime_grid"][0]),
    )
    ratio = Gp / Gpp
    k = int(np.argmax(ratio))
    sign = np.sign(Gp - Gpp)
    cross = [float(w[i]) for i in range(len(w) - 1) if sign[i] != sign[i + 1]]
    return {
        "omega_cross": cross,
        "max_G_prime_over_G_double_prime": float(ratio[k]),
        "at_omega": float(w[k]),
        "one_over_tau_R": 1.0 / TAU_R,
    }


def draw(rec: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gk = rec["green_kubo"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    t = np.asarray(gk["lag_time"])
    Gm, Ge = (np.asarray(x) for x in gk["G"])
    keep = t > 0
    a.errorbar(t[keep], Gm[keep], Ge[keep], fmt=".", ms=3, label="G(t), Green-Kubo")
    a.set_xscale("log")
    a.set_yscale("symlog", linthresh=0.1)
    a.set_xlabel("t")
    a.set_ylabel("G(t)")
    a2 = a.twinx()
    rm, re = (np.asarray(x) for x in gk["eta_running"])
    a2.plot(t, rm, "C1-", label="running integral")
    a2.fill_between(t, rm - re, rm + re, color="C1", alpha=0.3)
    le = rec["green_kubo_vs_lees_edwards"]["eta_lees_edwards_0.3"]
    a2.axhline(le[0], color="k", ls="--", lw=0.8, label="Lees-Edwards eta, rate 0.3")
    a2.set_ylabel("int_0^t G dt")
    a2.legend(loc="lower right", fontsize=8)
    a.legend(loc="upper right", fontsize=8)
    w = np.asarray(gk["omega_grid"])
    for key, c, lab in (
        ("G_prime_grid", "C0", "G'"),
        ("G_double_prime_grid", "C3", "G''"),
    ):
        m, e = (np.asarray(x) for x in gk[key])
        b.plot(w, m, c + "-", label=f"{lab} Green-Kubo")
        b.fill_between(w, m - e, m + e, color=c, alpha=0.3)
    for r in rec["saos_vs_green_kubo"]:
        b.errorbar(
            r["omega"], r["G_prime_saos"][0], r["G_prime_saos"][1], fmt="o", color="C0"
        )
        b.errorbar(
            r["omega"],
            r["G_double_prime_saos"][0],
            r["G_double_prime_saos"][1],
            fmt="s",
            color="C3",
        )
    b.plot([], [], "ko", label="SAOS (Lees-Edwards, homogeneous drive)")
    b.axvline(1.0 / rec["tau_R"], color="k", ls=":", lw=0.8, label="1/tau_R")
    b.set_xscale("log")
    b.set_yscale("log")
    b.set_xlabel("omega")
    b.set_ylabel("G', G''")
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--part",
        choices=["green-kubo", "saos", "saos-bc", "steady", "creep", "compare"],
    )
    ap.add_argument("--quick", action="store_true", help="every part, ~1 minute")
    ap.add_argument("--out", default="melt_lve_out")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=160000)
    ap.add_argument("--blocks", type=int, default=16)
    ap.add_argument("--omega", type=float, default=1.0)
    ap.add_argument("--cycles", type=float, default=11.0)
    ap.add_argument("--gamma-dot", type=float, default=1.0)
    ap.add_argument("--stress", type=float, default=13.03)
    ap.add_argument("--guess", type=float, default=1.5)
    ap.add_argument("--record", default=None, help="compare: the JSON to write")
    ap.add_argument("--figure", default=None, help="compare: the PNG to write")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.quick:
        part_green_kubo(out, 1, 8000, 4, True)
        part_saos(out, 10.0, 3.0, 1, True)
        part_saos(out, 10.0, 3.0, 1, True, boundary=True)
        part_steady(out, 1.0, 3000, 1, True)
        part_creep(out, 13.0, 1.5, 3000, 1, True)
        figure = out / "figure.png" if available("matplotlib") else None
        part_compare(out, out / "record.json", figure)
        return 0
    if a.part == "green-kubo":
        part_green_kubo(out, a.seed, a.steps, a.blocks, False)
    elif a.part in ("saos", "saos-bc"):
        part_saos(out, a.omega, a.cycles, a.seed, False, a.part == "saos-bc")
    elif a.part == "steady":
        part_steady(out, a.gamma_dot, a.steps, a.seed, False)
    elif a.part == "creep":
        part_creep(out, a.stress, a.guess, a.steps, a.seed, False)
    elif a.part == "compare":
        part_compare(out, a.record and Path(a.record), a.figure and Path(a.figure))
    else:
        ap.error("give --part or --quick")
    return 0


if __name__ == "__main__":
    sys.exit(main())

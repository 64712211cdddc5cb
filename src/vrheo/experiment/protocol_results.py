"""Results of time-dependent protocols and of the Green-Kubo sampler.

One function per protocol kind, registered in :data:`PROTOCOL_RESULTS`. Each
adds its scalars (value, error, unit) to the result table and returns its
curves, which go into results.json under ``protocol`` and into
``curve_<name>.csv`` (docs/theory.md section 12, ``vrheo.measure.viscoelastic``,
``vrheo.measure.green_kubo``). The stress signal is the flow family's
(``rheology.flow_signal``): ``sigma_xy`` in shear, the normal-stress
difference in extension.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.derived import protocol_numbers
from ..measure import rheology as rh
from ..measure import viscoelastic as ve
from ..measure.statistics import MeanWithError, mean_with_error, ratio_of

if TYPE_CHECKING:
    from .core import Experiment
    from .results import ResultTable

Curves = dict[str, dict[str, list[float]]]
#: protocols whose steady-flow family results (constant rate) do not apply
NOT_STEADY = ("cessation", "step", "oscillatory", "creep")
#: headline quantity (name, unit) of each protocol kind
PROTOCOL_MAIN = {
    "oscillatory": ("G_double_prime", "stress"),
    "step": ("eta_0_step", "viscosity"),
    "creep": ("creep_rate", "1/time"),
    "cessation": ("kT", "energy"),
}


def _signal(exp: Experiment, series: dict[str, np.ndarray]) -> np.ndarray:
    D = exp.cfg.geometry.dim
    S = np.zeros((series["step"].size, 3, 3))
    for a in range(D):
        for b in range(D):
            S[:, a, b] = series[f"sigma_{'xyz'[a]}{'xyz'[b]}"]
    preset = "none" if exp.user_field else exp.cfg.flow.preset
    return rh.flow_signal(S, preset)


def startup_results(t: ResultTable, exp: Experiment, u: dict[str, str]) -> Curves:
    """``eta+(gamma)`` (``eta_E+`` in extension), its overshoot over the
    plateau of the production samples."""
    s = exp.recorder.series()
    r0 = float(exp.cfg.main_rate() or 1.0)
    y = _signal(exp, s) / r0
    n = exp.cfg.protocol.curve_points
    on = s["time"] > (exp.cfg.protocol.t_start or 0.0)  # after the rest
    curve = ve.binned_curve(s["strain"][on], y[on], n)
    prod = exp.recorder.production()
    plateau = mean_with_error(_signal(exp, prod) / r0, equilibrate=False)
    ov = ve.overshoot(curve, plateau)
    name = "eta_plus" if exp.cfg.flow.preset == "simple_shear" else "eta_E_plus"
    t.put(f"{name}_plateau", plateau, u["viscosity"], "start-up plateau of "
         "the transient viscosity (production samples)")  # fmt: skip
    ratio = MeanWithError(ov["ratio"], ov["ratio_error"], n=int(curve.count.sum()))
    t.put("overshoot_ratio", ratio, "1", f"largest bin of {name} / plateau")
    t["overshoot_strain"] = _plain(ov["x"], "1", "strain of the largest bin")
    t["overshoot_excess_sigma"] = _plain(
        ov["excess_sigma"],
        "1",
        "(max - plateau) in standard errors; an overshoot beyond the noise "
        f"when above {ov['threshold_sigma']:.2f} (99 % of the largest of "
        f"{curve.mean.size} noisy bins)",
    )
    return {name: curve.as_dict("strain", name)}


def cessation_results(t: ResultTable, exp: Experiment, u: dict[str, str]) -> Curves:
    """The stress decay after the flow stops: ``eta-(t) = signal / r_0``."""
    s = exp.recorder.series()
    r0 = float(exp.cfg.main_rate() or 1.0)
    amp = exp.protocol.amplitude
    t_stop = getattr(amp, "t_stop", 0.0)
    keep = s["time"] >= t_stop
    curve = ve.binned_curve(
        s["time"][keep] - t_stop,
        _signal(exp, s)[keep] / r0,
        exp.cfg.protocol.curve_points,
    )
    return {"eta_minus": curve.as_dict("time_since_stop", "eta_minus")}


def step_results(t: ResultTable, exp: Experiment, u: dict[str, str]) -> Curves:
    """``G(t) = signal(t)/gamma_0`` after the pulse and ``eta_0 = int sigma dt /
    gamma_0`` over the whole run (linear response: the integral of G)."""
    s = exp.recorder.series()
    p = exp.cfg.protocol
    gamma0 = float(p.strain or 0.0)
    y = _signal(exp, s) / gamma0
    t0 = p.t_start or 0.0
    assert p.pulse is not None  # the checks
    keep = s["time"] > t0 + p.pulse
    curve = ve.binned_curve(s["time"][keep] - t0 - p.pulse, y[keep], p.curve_points)
    on = s["time"] > t0
    T = float(s["time"][-1]) - t0
    m = mean_with_error(y[on], equilibrate=False).scaled(T)
    t.put("eta_0_step", m, u["viscosity"], "int_0^T sigma dt / gamma_0 (the "
         "integral of G(t): eta_0 once G has decayed)")  # fmt: skip
    return {"relaxation_modulus": curve.as_dict("time_since_pulse", "G")}


def oscillatory_results(t: ResultTable, exp: Experiment, u: dict[str, str]) -> Curves:
    """``G'``, ``G''``, ``tan delta``, ``I3/I1``, ``I5/I1`` and the Lissajous
    curves of the last cycle."""
    s = exp.recorder.series()
    cfg, p = exp.cfg, exp.cfg.protocol
    num = protocol_numbers(cfg, exp.sim.dt, exp.n_steps)
    r0 = float(cfg.main_rate() or 1.0)
    assert p.omega is not None
    gamma0 = r0 * cfg.amplitude_scale() / p.omega  # signed
    y = _signal(exp, s)
    fit = ve.oscillatory_fit(s["time"], y, p.omega, gamma0, p.skip_cycles)
    eta = cfg.fluid.eta
    t.put("G_prime", fit.G_storage, u["stress"], "storage modulus a_1/gamma_0")
    t.put("G_double_prime", fit.G_loss, u["stress"], "loss modulus b_1/gamma_0")
    t.put("eta_prime", fit.G_loss.scaled(1.0 / p.omega), u["viscosity"],
         "dynamic viscosity G''/omega")  # fmt: skip
    norm = fit.G_loss.scaled(1.0 / (eta * p.omega))
    t.put("G_double_prime_over_eta_omega", norm, "1",
         "G''/(input eta omega): Newtonian 1 (x the fluid's eta/eta_in)")  # fmt: skip
    t.put("G_prime_over_G_double_prime", ratio_of(fit.G_storage, fit.G_loss), "1",
         "tan(delta)^-1 = G'/G'' (Newtonian 0)")  # fmt: skip
    for n, m in fit.harmonic_ratio.items():
        t.put(f"I{n}_over_I1", m, "1", f"harmonic {n} over the first")
    period = 2.0 * math.pi / p.omega
    last = s["time"] >= s["time"][-1] - period
    lissajous = {
        "time": s["time"][last].tolist(),
        "strain": (s["strain"][last]).tolist(),
        "rate": (s["rate"][last]).tolist(),
        "stress": y[last].tolist(),
    }
    cycles = {
        "cycle": list(range(p.skip_cycles, p.skip_cycles + fit.n_cycles)),
        "G_prime": (fit.per_cycle[:, 1] / gamma0).tolist(),
        "G_double_prime": (fit.per_cycle[:, 2] / gamma0).tolist(),
    }
    t["strain_amplitude"] = _plain(abs(gamma0), "1", "gamma_0")
    t["penetration_over_core"] = _plain(
        num["penetration_over_core"], "1", "sqrt(2 nu/omega) / core edge (>> 1: "
        "homogeneous by boundary driving)",
    )  # fmt: skip
    return {"lissajous": lissajous, "moduli_per_cycle": cycles}


def creep_results(t: ResultTable, exp: Experiment, u: dict[str, str]) -> Curves:
    """The rate the controller settles at (production samples), the
    viscosity ``sigma_0/rate`` and the compliance ``J(t) = gamma(t)/sigma_0``."""
    s = exp.recorder.series()
    prod = exp.recorder.production()
    p = exp.cfg.protocol
    assert p.stress is not None
    rate = mean_with_error(prod["rate"], equilibrate=False)
    t.put("creep_rate", rate, "1/time", "mean imposed rate under the set stress")
    stress = mean_with_error(prod["sigma_xy"], equilibrate=False)
    t.put("creep_stress", stress, u["stress"], "mean measured sigma_xy")
    visc = ratio_of(MeanWithError(p.stress, 0.0), rate)  # sigma_0 is exact
    t.put("creep_viscosity", visc, u["viscosity"], "sigma_0 / creep_rate")
    n = p.curve_points
    J = ve.binned_curve(s["time"], s["strain"] / p.stress, n)
    g = ve.binned_curve(s["time"], s["rate"], n)
    return {
        "compliance": J.as_dict("time", "J"),
        "rate": g.as_dict("time", "rate"),
    }


def green_kubo_results(t: ResultTable, exp: Experiment, u: dict[str, str]) -> Curves:
    """``eta_0`` by Green-Kubo (mean and error over the blocks), ``G(t)``, the
    running integral and ``G*(omega)``."""
    from ..measure.green_kubo import complex_modulus, viscosity_integral

    gk = exp.green_kubo
    kT, dt, eta_in = exp.fluid.kT, exp.sim.dt, exp.cfg.fluid.eta
    tl, Gb = gk.modulus_blocks(kT, dt)
    nb = Gb.shape[0]
    if nb < 2:
        return {}
    eta_run = viscosity_integral(tl, Gb)  # (B, K)

    def over_blocks(e: np.ndarray) -> MeanWithError:
        return MeanWithError(float(e.mean()), float(e.std(ddof=1) / math.sqrt(nb)),
                             n=nb, n_eff=float(nb))  # fmt: skip

    m = over_blocks(eta_run[:, -1])
    t.put("eta_0_green_kubo", m, u["viscosity"], "int_0^t_max G(t) dt over "
         f"{nb} blocks, the causal estimator (lag-0 spike: the dissipative/random "
         "part)")  # fmt: skip
    t.put("eta_0_green_kubo_over_eta", m.scaled(1.0 / eta_in), "1",
         "Green-Kubo eta_0 / input eta")  # fmt: skip
    runs = {}
    for name, key, what in (
        ("plain", "eta_0_green_kubo_plain", "the plain autocorrelation <P(t) P(0)>"),
        ("dropped", "green_kubo_dropped", "<R(t) P(0)> at t > 0, the part the "
         "causal estimator leaves out (zero in expectation)"),
    ):  # fmt: skip
        runs[name] = viscosity_integral(*gk.modulus_blocks(kT, dt, estimator=name))
        e = runs[name][:, -1]
        t.put(key, over_blocks(e), u["viscosity"], f"int_0^t_max of {what}")
        t.put(f"{key}_over_eta", over_blocks(e / eta_in), "1", f"{key} / input eta")
    t_max = float(tl[-1])
    omega = np.geomspace(2 * math.pi / t_max, 0.2 / exp.sim.dt, 24)
    Gp, Gpp = complex_modulus(tl, Gb, omega, t_max)
    return {
        "green_kubo_G": {
            "time": tl.tolist(),
            **_over_blocks("G", Gb),
            **_over_blocks("eta_running", eta_run),
            **_over_blocks("eta_running_plain", runs["plain"]),
            **_over_blocks("eta_running_dropped", runs["dropped"]),
        },
        "green_kubo_moduli": {
            "omega": omega.tolist(),
            **_over_blocks("G_prime", Gp),
            **_over_blocks("G_double_prime", Gpp),
        },
    }


def _over_blocks(name: str, blocks: np.ndarray) -> dict[str, list[float]]:
    """``name`` and ``name_error``: the mean over the blocks (axis 0) and its
    standard error."""
    sem = blocks.std(axis=0, ddof=1) / math.sqrt(blocks.shape[0])
    return {name: blocks.mean(axis=0).tolist(), f"{name}_error": sem.tolist()}


def _plain(value: float, unit: str, doc: str) -> dict[str, Any]:
    return {"value": float(value), "error": float("nan"), "unit": unit,
            "n_samples": 1, "description": doc}  # fmt: skip


PROTOCOL_RESULTS: dict[str, Callable[[ResultTable, Experiment, dict[str, str]], Curves]]
PROTOCOL_RESULTS = {
    "startup": startup_results,
    "cessation": cessation_results,
    "step": step_results,
    "oscillatory": oscillatory_results,
    "creep": creep_results,
}


def time_dependent_results(t: ResultTable, exp: Experiment) -> dict[str, Any] | None:
    """Add the protocol's and Green-Kubo's scalars to ``t``; return the
    ``protocol`` block of results.json (None for a steady run without
    Green-Kubo)."""
    cfg = exp.cfg
    kind = cfg.protocol.kind
    if kind == "steady" and exp.green_kubo is None:
        return None
    D = cfg.geometry.dim
    u = {
        "stress": "force/length" if D == 2 else "force/length^2",
        "viscosity": "mass/time" if D == 2 else "mass/(length time)",
    }
    curves: Curves = {}
    fn = PROTOCOL_RESULTS.get(kind)
    if fn is not None:
        curves.update(fn(t, exp, u))
    if exp.green_kubo is not None:
        curves.update(green_kubo_results(t, exp, u))
    return {
        "numbers": protocol_numbers(cfg, exp.sim.dt, exp.n_steps),
        "curves": curves,
    }

"""Results of an experiment: every reported quantity with its standard error.

One function per flow family, registered in :data:`FLOW_RESULTS`; each
turns the recorder's stress series into the family's rheology
(``vrheo.measure.rheology``, docs/theory.md section 7) using the imposed
rates. The chains' statistics and their part of the stress, the measured
core gradient and the velocity error are added when they apply. Every
standard error is ``sqrt(g Var / N)`` with the statistical inefficiency ``g``
of ``vrheo.measure.statistics.mean_with_error`` (the configured equilibration
steps are already discarded).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..io.body_force import couette_speed
from ..measure import rheology as rh
from ..measure.statistics import MeanWithError, mean_with_error
from .protocol_results import NOT_STEADY, time_dependent_results
from .recorder import _COMPONENTS, _cname

if TYPE_CHECKING:
    from ..io.schema import ExperimentConfig
    from .core import Experiment

#: headline quantity (name, unit) of each flow family ("user": a field file
#: or nodal velocities)
MAIN_QUANTITY = {
    "none": ("kT", "energy"),
    "simple_shear": ("eta_s_over_eta", "1"),
    "planar_extension": ("trouton_input", "1"),
    "uniaxial_extension": ("trouton_input", "1"),
    "mixed": ("eta_principal_over_eta", "1"),
    "user": ("velocity_l2_error", "1"),
}


#: results entry of the L2 error against the number of samples: a curve,
#: kept out of the quantities of results.json and of the results table
L2_CURVE = "velocity_l2_by_samples"
#: results entries that are not quantities
NOT_QUANTITIES = ("performance", "protocol", L2_CURVE)


class ResultTable(dict):
    """``{name: {value, error, unit, n_samples, statistical_inefficiency,
    n_eff, description}}`` being filled."""

    def put(self, name: str, mwe: MeanWithError, unit: str, doc: str) -> None:
        """Add an analysed quantity."""
        self[name] = {
            "value": float(mwe.mean),
            "error": float(mwe.sem),
            "unit": unit,
            "n_samples": int(mwe.n),
            "statistical_inefficiency": float(mwe.g),
            "n_eff": float(mwe.n_eff),
            "description": doc,
        }

    def put_series(self, name: str, series: np.ndarray, unit: str, doc: str) -> None:
        """Analyse a time series (no equilibration detection) and add it."""
        self.put(
            name, mean_with_error(np.asarray(series), equilibrate=False), unit, doc
        )


@dataclass(frozen=True)
class FlowContext:
    """What a flow family's results need: the production stress series
    ``S`` (n, 3, 3), the config, the imposed gradient and the units."""

    S: np.ndarray
    cfg: ExperimentConfig
    L: np.ndarray
    rates: dict[str, float]
    stress_unit: str
    viscosity_unit: str


def shear_results(t: ResultTable, c: FlowContext) -> MeanWithError:
    """eta_s = sigma_xy / gamma_dot, N1, Psi1 (and N2 in 3D)."""
    flow, eta, su = c.cfg.flow, c.cfg.fluid.eta, c.stress_unit
    es = rh.shear_viscosity(c.S, flow.gamma_dot)
    t.put("eta_s", es, c.viscosity_unit, "shear viscosity sigma_xy / gamma_dot")
    t.put(
        "eta_s_over_eta",
        es.scaled(1.0 / eta),
        "1",
        "measured shear viscosity over the input eta",
    )
    n1, n2 = rh.normal_stress_differences(c.S)
    t.put("N1", n1, su, "first normal stress difference sigma_xx - sigma_yy")
    t.put(
        "Psi1",
        n1.scaled(1.0 / flow.gamma_dot**2),
        f"{su}*time^2",
        "first normal stress coefficient N1 / gamma_dot^2",
    )
    if c.cfg.geometry.dim == 3:
        t.put("N2", n2, su, "second normal stress difference sigma_yy - sigma_zz")
    return es


def planar_extension_results(t: ResultTable, c: FlowContext) -> MeanWithError:
    """eta_E = (sigma_xx - sigma_yy)/eps_dot, its Trouton ratio against the
    input eta, and the principal-stress form."""
    flow, eta = c.cfg.flow, c.cfg.fluid.eta
    eE = rh.planar_extensional_viscosity(c.S, flow.epsilon_dot)
    t.put(
        "eta_E",
        eE,
        c.viscosity_unit,
        "planar extensional viscosity (sigma_xx - sigma_yy)/eps_dot (Newtonian 4 eta)",
    )
    t.put("trouton_input", eE.scaled(1.0 / eta), "1", "eta_E / input eta (Newtonian 4)")
    eP = rh.planar_extensional_viscosity(c.S, c.rates["lambda_E"], "principal")
    t.put("eta_E_principal", eP, c.viscosity_unit, "(sigma_1 - sigma_2)/lambda_E")
    return eE


def uniaxial_extension_results(t: ResultTable, c: FlowContext) -> MeanWithError:
    """eta_U = [sigma_xx - (sigma_yy + sigma_zz)/2]/eps_dot and its Trouton
    ratio against the input eta."""
    flow, eta = c.cfg.flow, c.cfg.fluid.eta
    eU = rh.uniaxial_extensional_viscosity(c.S, flow.epsilon_dot)
    t.put(
        "eta_U",
        eU,
        c.viscosity_unit,
        "uniaxial extensional viscosity "
        "[sigma_xx - (sigma_yy + sigma_zz)/2]/eps_dot (Newtonian 3 eta)",
    )
    t.put("trouton_input", eU.scaled(1.0 / eta), "1", "eta_U / input eta (Newtonian 3)")
    return eU


def mixed_results(t: ResultTable, c: FlowContext) -> None:
    """(sigma_1 - sigma_2)/(4 lambda_E eta) and the deviatoric stress against
    the Newtonian eta (L + L^T), for a flow with an extensional part."""
    if not c.rates["lambda_E"] > 0:
        return None
    eta, D = c.cfg.fluid.eta, c.cfg.geometry.dim
    eP = rh.planar_extensional_viscosity(c.S, c.rates["lambda_E"], "principal")
    # sigma_1 - sigma_2 = 4 eta lambda_E for any 2D linear flow
    t.put(
        "eta_principal_over_eta",
        eP.scaled(0.25 / eta),
        "1",
        "(sigma_1 - sigma_2)/(4 lambda_E eta): 1 for a Newtonian fluid",
    )
    cmp_ = rh.newtonian_comparison(c.S, c.L, eta, D)
    for a in range(D):
        for b in range(a, D):
            t.put(
                f"dev_{'xyz'[a]}{'xyz'[b]}",
                cmp_.measured[a, b],
                c.stress_unit,
                f"deviatoric stress; Newtonian {cmp_.predicted[a, b]:.6g}",
            )
    return None


#: flow family -> its results; returns the family's viscosity (for the
#: chains' part) or None
FLOW_RESULTS: dict[str, Callable[[ResultTable, FlowContext], MeanWithError | None]] = {
    "simple_shear": shear_results,
    "planar_extension": planar_extension_results,
    "uniaxial_extension": uniaxial_extension_results,
    "mixed": mixed_results,
}


def _state_results(t: ResultTable, prod: dict[str, np.ndarray], D: int, su: str):
    """Temperature, density, pressures and the stress components."""
    t.put_series(
        "kT",
        prod["kT"],
        "energy",
        "kinetic temperature of the peculiar velocities v - v_bar",
    )
    t.put_series("rho", prod["rho"], "mass/length^D", "mean mass density m d_i")
    t.put_series("p_eos", prod["p_eos"], su, "mean Tait pressure p_i")
    trace = cast(np.ndarray, sum(prod[_cname(a, a)] for a in range(D)))
    t.put_series("pressure", -trace / D, su, "virial pressure -tr(sigma)/D")
    for a, b in _COMPONENTS[D]:
        if a <= b:
            t.put_series(
                _cname(a, b),
                prod[_cname(a, b)],
                su,
                f"IK stress {'xyz'[a]}{'xyz'[b]} of the measured region",
            )


def _channel_bins(exp: Experiment) -> np.ndarray:
    """Mask of the profile bins more than h/2 from the wall faces of a
    walled channel."""
    from ..io.body_force import channel_gap

    cfg, y = exp.cfg, exp.recorder.slabs.centres
    y_lo, y_hi = channel_gap(cfg) or (0.0, float(exp.sim.L[1]))
    return (y > y_lo + 0.5 * cfg.h) & (y < y_hi - 0.5 * cfg.h)


def _put_viscosity(
    t: ResultTable, name: str, eta: MeanWithError, exp: Experiment, vu: str,
    doc: str, what: str,
) -> None:  # fmt: skip
    """``name`` and ``name_over_eta`` (over the input eta)."""
    t.put(name, eta, vu, doc)
    ratio = eta.scaled(1.0 / exp.cfg.fluid.eta)
    t.put(f"{name}_over_eta", ratio, "1", f"{what} over the input eta")


def body_force_results(t: ResultTable, exp: Experiment, vu: str) -> MeanWithError:
    """The viscosity fitted to the velocity profile of a ``[body_force]``
    channel, from the profile blocks (docs/theory.md section 10): a free
    parabola between the walls (``uniform``; bins half a kernel off the wall
    faces) or the reverse-Poiseuille shape over the period."""
    cfg, sl = exp.cfg, exp.recorder.slabs
    bf = cfg.body_force
    assert bf is not None
    blocks = sl.block_estimates()
    vx, edges, y = blocks["velocity"][..., 0], sl.edges, sl.centres
    if bf.kind == "reverse_poiseuille":
        rho = float(np.mean(sl.mass_density))
        L_y = float(exp.sim.L[1])
        eta, _ = rh.reverse_poiseuille_viscosity(edges, vx, L_y, bf.g, rho, blocks=True)
        how = "reverse-Poiseuille profile fit"
    else:
        inner = _channel_bins(exp)
        rho = float(np.mean(sl.mass_density[inner]))
        eta, _ = rh.poiseuille_viscosity(y[inner], vx[:, inner], bf.g, rho)
        how = "parabola fit between the walls"
    doc = f"viscosity of the body-force channel flow ({how}, {len(vx)} blocks)"
    _put_viscosity(t, "eta_poiseuille", eta, exp, vu, doc, "fitted channel viscosity")
    return eta


def couette_results(t: ResultTable, exp: Experiment, vu: str) -> MeanWithError:
    """Walled Couette flow (walls moving relative to each other along x, no
    body force): per profile block, the slope of a straight line through the
    bins more than h/2 from the walls and their mean shear stress,
    ``eta = sigma_xy / (dv_x/dy)``; the mean and error over the blocks
    (docs/theory.md section 10)."""
    cfg, sl = exp.cfg, exp.recorder.slabs
    y, inner = sl.centres, _channel_bins(exp)
    blocks = sl.block_estimates(cfg.measurement.random_stress)
    vx = blocks["velocity"][:, inner, 0]
    sxy = blocks["stress_total"][:, inner, 0, 1].mean(axis=1)
    rates = np.polyfit(y[inner], vx.T, 1)[0]
    slope = rh.block_mean(rates)
    eta = rh.block_mean(sxy / rates)
    doc = "walled Couette viscosity sigma_xy / (dv_x/dy) over the channel"
    t.put("gamma_dot_couette", slope, "1/time", "fitted shear rate of the channel")
    doc = f"{doc} ({len(vx)} blocks)"
    _put_viscosity(t, "eta_couette", eta, exp, vu, doc, "walled Couette viscosity")
    return eta


def experiment_results(
    exp: Experiment, include_performance: bool = True
) -> dict[str, Any]:
    """Every reported quantity of ``exp``: ``{name: {value, error, unit, ...}}``.

    Rheology uses the imposed rates; the core's measured gradient (a linear
    fit of the velocity map, ``vrheo.flow.metrics.fit_linear_field``) is
    reported next to them.
    """
    prod = exp.recorder.production()
    cfg = exp.cfg
    D = cfg.geometry.dim
    t = ResultTable()
    if prod["step"].size < 2:
        return dict(t)
    su = "force/length" if D == 2 else "force/length^2"
    vu = "mass/time" if D == 2 else "mass/(length time)"
    _state_results(t, prod, D, su)
    preset = cfg.flow.preset if not exp.user_field else "none"
    ctx = FlowContext(
        exp.recorder.stress_series(), cfg, exp.L, rh.strain_rates(exp.L), su, vu
    )
    family = FLOW_RESULTS.get(preset)
    if cfg.protocol.kind in NOT_STEADY:  # no constant rate to divide by
        family = None
    total = family(t, ctx) if family is not None else None
    if cfg.body_force is not None:
        total = body_force_results(t, exp, vu)
    elif couette_speed(cfg) is not None:
        total = couette_results(t, exp, vu)
    if exp.recorder.tracer:
        full = exp.recorder.series()
        t["tracer_D_final"] = {
            "value": float(full["tracer_D"][-1]),
            "error": float("nan"),
            "unit": "1",
            "n_samples": 1,
            "description": "deformation (a-b)/(a+b) of the tracer droplet at "
            "the last sample (planar extension: tanh(eps_dot t))",
        }
    if exp.chains is not None:
        chain_results(t, exp, prod)
        if total is not None:  # (a time-dependent protocol has no steady rate)
            polymer_stress_results(t, exp, preset, total, ctx)
    if (exp.domain is not None or exp.streaming is not None) and (
        cfg.protocol.kind not in NOT_STEADY
    ):
        t.update(flow_metrics(exp))
    block = time_dependent_results(t, exp)
    if block is not None:
        t["protocol"] = block
    if include_performance and exp.steps_timed:
        rate = exp.steps_timed / max(exp.wall_time, 1e-12)
        t["performance"] = {
            "steps_per_s": rate,
            "particle_steps_per_s": rate * exp.sim.state.n,
            "threads": exp.threads,
            "wall_time_s": exp.wall_time,
        }
    return dict(t)


def polymer_stress_results(
    t: ResultTable,
    exp: Experiment,
    preset: str,
    total: MeanWithError | None,
    c: FlowContext,
) -> None:
    """The chains' part of the rheology (paper Fig. 11b): the same
    quantities from the bond (FENE) stress alone, and the measured
    viscosity ``total`` (the preset's, already analysed) less the input
    SDPD viscosity (the solvent's)."""
    Sb = exp.recorder.stress_series("bond_")
    flow, eta = exp.cfg.flow, exp.cfg.fluid.eta
    su, vu = c.stress_unit, c.viscosity_unit

    def less(x, v: float):
        return dataclasses.replace(x, mean=x.mean - v)

    extension: dict[str, tuple[str, Callable[..., MeanWithError], int]] = {
        "planar_extension": ("eta_E", rh.planar_extensional_viscosity, 4),
        "uniaxial_extension": ("eta_U", rh.uniaxial_extensional_viscosity, 3),
    }
    if preset == "simple_shear":
        gd = flow.gamma_dot
        t.put(
            "eta_bonded",
            rh.shear_viscosity(Sb, gd),
            vu,
            "bond (FENE) part of the shear viscosity sigma^bond_xy / gamma_dot",
        )
        t.put(
            "eta_minus_eta_input",
            less(total, eta),
            vu,
            "polymer contribution eta_s - eta (input eta as the solvent's)",
        )
        t.put(
            "N1_bonded",
            rh.normal_stress_differences(Sb)[0],
            su,
            "bond part of N1, sigma^bond_xx - sigma^bond_yy",
        )
    elif preset in extension:
        name, viscosity, trouton = extension[preset]
        e = flow.epsilon_dot
        t.put(f"{name}_bonded", viscosity(Sb, e), vu, f"bond (FENE) part of {name}")
        t.put(
            f"{name}_minus_{trouton}eta_input",
            less(total, trouton * eta),
            vu,
            f"polymer contribution {name} - {trouton} eta (Newtonian solvent)",
        )


def chain_results(t: ResultTable, exp: Experiment, prod: dict[str, np.ndarray]) -> None:
    """Chain statistics of the production samples with standard errors
    (``vrheo.measure.chains``; samples without a chain in the measured
    region are skipped)."""
    ok = np.isfinite(prod["chain_R2"])
    if ok.sum() < 2:
        return
    where = "core" if exp.domain is not None else "box"
    t.put_series(
        "chain_R2",
        prod["chain_R2"][ok],
        "length^2",
        f"mean squared end-to-end distance <R^2> of the chains ({where})",
    )
    chains = exp.cfg.fluid.chains
    assert chains is not None and exp.chains is not None
    ref = chains.R2_reference
    if ref is not None:
        t.put_series(
            "chain_R2_over_R2_0",
            prod["chain_R2"][ok] / ref,
            "1",
            f"chain stretch <R^2>/<R^2>_0 (<R^2>_0 = {ref:g} without flow)",
        )
    t.put_series(
        "chain_Rg2",
        prod["chain_Rg2"][ok],
        "length^2",
        "mean squared radius of gyration <Rg^2>",
    )
    D = exp.cfg.geometry.dim
    iso = {2: "pi/4", 3: "1 rad"}[D]
    t.put_series(
        "chain_theta",
        prod["chain_theta"][ok],
        "rad",
        "mean angle <theta> of the end-to-end vectors to the direction "
        f"{exp.chains.direction.round(6).tolist()} (isotropic {iso})",
    )
    t.put_series(
        "chain_theta_deg",
        np.degrees(prod["chain_theta"][ok]),
        "deg",
        "<theta> in degrees",
    )
    for a, b in _COMPONENTS[D]:
        if a <= b:
            col = f"chain_RR_{'xyz'[a]}{'xyz'[b]}"
            t.put_series(
                col,
                prod[col][ok],
                "length^2",
                f"conformation tensor <R_{'xyz'[a]} R_{'xyz'[b]}>",
            )


def flow_metrics(exp: Experiment) -> dict[str, Any]:
    """Measured core gradient and relative L2 error of the velocity map."""
    from ..flow.metrics import fit_linear_field

    rec = exp.recorder
    D = exp.cfg.geometry.dim
    ok = rec.map_count > 0
    if ok.sum() < D + 1:
        return {}
    v = rec.map_velocity()
    cen = rec.map_centres()
    G, _, _ = fit_linear_field(cen, np.nan_to_num(v), rec.map_count, D)
    assert exp.streaming is not None  # a boundary flow or Lees-Edwards
    target = exp.streaming(cen)
    den = np.sqrt(np.sum(target[ok, :D] ** 2))
    out: dict[str, Any] = {}
    L = exp.L
    for a in range(D):
        for b in range(D):
            if exp.user_field or L[a, b] != 0 or (a, b) == (0, 1):
                out[f"L_{'xyz'[a]}{'xyz'[b]}_measured"] = {
                    "value": float(G[a, b]),
                    "error": float("nan"),
                    "unit": "1/time",
                    "n_samples": int(rec.prof_samples),
                    "description": "core velocity gradient, linear fit of "
                    "the velocity map"
                    + ("" if exp.user_field else f" (imposed {L[a, b]:.6g})"),
                }
    if den > 0:
        out.update(_l2_results(rec.map.l2_error_stats(target), int(rec.prof_samples)))
    return out


def _l2_results(st: dict[str, Any], n: int) -> dict[str, Any]:
    """The velocity map's L2 error, its noise and systematic parts, and the
    error against the number of samples (``velocity_l2_by_samples``, a curve
    rather than a quantity)."""
    where = "over the map bins (edge ~h/2) of the measured region"
    docs = {
        "velocity_l2_error": f"||v - v_bar||_2 / ||v_bar||_2 {where} "
        "(error: jackknife over blocks)",
        "velocity_l2_noise": "the part of velocity_l2_error expected from "
        "the thermal scatter of the bin means alone",
        "velocity_l2_systematic": "sqrt(E^2 - noise^2): the part of the L2 "
        "error that more samples would not remove",
    }
    vals = {
        "velocity_l2_error": (st["error"], st["stderr"]),
        "velocity_l2_noise": (st["noise"], math.nan),
        "velocity_l2_systematic": (st["systematic"], math.nan),
    }
    out: dict[str, Any] = {
        k: {
            "value": float(v),
            "error": float(e),
            "unit": "1",
            "n_samples": n,
            "description": docs[k],
        }
        for k, (v, e) in vals.items()
    }
    if st["cumulative"]:
        out[L2_CURVE] = {
            "n_samples": st["cumulative_samples"],
            "velocity_l2_error": [float(x) for x in st["cumulative"]],
        }
    return out

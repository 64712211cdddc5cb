"""Paper Fig. 4: buffer and core size against the measured viscosities.

Through the boundary condition, the paper's fluid (eta_in = 3):

* a-b: the shear viscosity against the buffer-to-core ratio ``l_0/l`` (0.1
  to 1.2) for cores of 4h and 8h, and the distribution of the normalised
  core stress ``sigma_xy / (eta_in gamma_dot)`` at the two ends;
* c-d: the shear viscosity against the core size at ``l_0/l = 0.4`` for
  ``rho0 = 1`` and ``0.9``, with the stress distributions;
* e: the Trouton ratio ``eta_E / eta_in`` of planar extension against the
  buffer size for a 12.5h core (the paper: buffers below 3h deviate);
* f: the Trouton ratio against the core size for a 3.75h buffer, from the
  input viscosity and from the shear viscosity measured in the same box;
* the particle overhead of the buffer under three definitions, against the
  paper's "20 to 50 per cent" for buffers of ~3.75h (docs/paper.md says
  which definition the paper's range fits).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .core import (
    Item,
    ItemResult,
    Row,
    base_config,
    run_points,
    series_of,
    stress_pdf,
    value,
    with_keys,
)

SHEAR, PLANAR = "shear_bc.toml", "planar_bc.toml"
#: the fluid's own viscosity over the input eta (Lees-Edwards, docs/validation.md)
OWN_ETA = (1.041, 0.010)
RATIOS = (0.1, 0.4, 0.8, 1.2)  # l_0 / l, panel a
CORES_A = (4.0, 8.0)  # l / h, panel a
CORES_C = (4.0, 8.0, 12.0)  # l / h, panel c (l_0 / l = 0.4)
BUFFERS_E = (1.0, 2.0, 3.0, 3.75, 5.0)  # l_0 / h, panel e (l = 12.5 h)
CORES_F = (4.0, 8.0, 12.5, 16.0)  # l / h, panel f (l_0 = 3.75 h)


def _h(base: dict[str, Any]) -> float:
    return float(base["fluid"]["h_over_dx"]) * float(base["geometry"]["dx"])


def _point(kind: str, l_h: float, l0_h: float, rho0: float) -> str:
    return f"{kind}_l{l_h:g}h_b{l0_h:g}h_rho{rho0:g}"


def _plan(quick: bool) -> dict[str, Any]:
    """The panels' (l/h, l_0/h, rho0) points; the quick variant keeps the
    ends of each series on small boxes."""
    if quick:
        a = [(4.0, 0.4), (4.0, 4.8)]
        c = [(4.0, 1.6)]
        e = [(4.0, 1.0), (4.0, 3.75)]
        f = [4.0]
    else:
        a = [(lc, round(r * lc, 2)) for lc in CORES_A for r in RATIOS]
        c = [(lc, round(0.4 * lc, 2)) for lc in CORES_C]
        e = [(12.5, b) for b in BUFFERS_E]
        f = list(CORES_F)
    return {"a": a, "c": c, "e": e, "f": f}


def _points(plan: dict[str, Any], quick: bool) -> dict[str, dict[str, Any]]:
    shear, planar = base_config(SHEAR), base_config(PLANAR)
    h = _h(shear)
    extra = {"run.steps": 150, "measurement.equilibration": 30} if quick else {}

    def make(base: dict[str, Any], l_h: float, l0_h: float, rho0: float):
        keys = {"geometry.l": l_h * h, "geometry.l_0": l0_h * h, "fluid.rho0": rho0}
        return with_keys(base, {**keys, **extra})

    pts: dict[str, dict[str, Any]] = {}
    for l_h, l0_h in plan["a"]:
        pts[_point("shear", l_h, l0_h, 1.0)] = make(shear, l_h, l0_h, 1.0)
    for l_h, l0_h in plan["c"]:
        for rho0 in (1.0, 0.9):
            pts[_point("shear", l_h, l0_h, rho0)] = make(shear, l_h, l0_h, rho0)
    for l_h, l0_h in plan["e"]:
        pts[_point("planar", l_h, l0_h, 1.0)] = make(planar, l_h, l0_h, 1.0)
    for l_h in plan["f"]:
        pts[_point("planar", l_h, 3.75, 1.0)] = make(planar, l_h, 3.75, 1.0)
        pts[_point("shear", l_h, 3.75, 1.0)] = make(shear, l_h, 3.75, 1.0)
    return pts


def overhead(l_h: float, l0_h: float, lbc_h: float = 2.0, dim: int = 2) -> dict:
    """The buffer's particle overhead, three ways, for a core ``l``, shell
    ``l_bc`` and buffer ``l_0`` (in units of h) at uniform density:
    ``N_0 / N_core`` (the paper's text: "N proportional to l^D"),
    ``N_0 / N_total`` and the per-axis ``2 l_0 / L_total``."""
    inner = l_h + 2 * lbc_h
    total = inner + 2 * l0_h
    n0 = total**dim - inner**dim
    return {
        "N0/N_core": n0 / l_h**dim,
        "N0/N_total": n0 / total**dim,
        "2l0/L_total": 2 * l0_h / total,
    }


def _z(v: tuple[float, float | None], ref: tuple[float, float]) -> float:
    return (v[0] - ref[0]) / math.hypot(v[1] or 0.0, ref[1])


def _shear_rate(r: dict[str, Any]) -> float:
    """The core's fitted shear rate over the imposed one (NaN without it)."""
    if "L_xy_measured" not in r:
        return math.nan
    return value(r, "L_xy_measured")[0] / float(base_config(SHEAR)["flow"]["gamma_dot"])


def _shear_rows(plan, res, rows, panels, out: Path, start: int) -> None:
    """Panels a-d."""
    sa, pdf_b = [], []
    for lc in sorted({lc for lc, _ in plan["a"]}):
        pts = [(l0, _point("shear", lc, l0, 1.0)) for c, l0 in plan["a"] if c == lc]
        vals = [value(res[p], "eta_s_over_eta") for _, p in pts]
        for (l0, p), v in zip(pts, vals, strict=True):
            rows.append(
                Row(
                    f"a: eta/eta_in, l = {lc:g}h, l_0/l = {l0 / lc:.2g}",
                    "independent of l_0/l (shear works down to l_0/l ~ 0.1)",
                    v[0],
                    v[1],
                    f"z = {_z(v, OWN_ETA):+.1f} against the fluid's own 1.041; "
                    f"core L_xy/gamma_dot = {_shear_rate(res[p]):.3f}",
                )
            )
        sa.append(series_of(f"l = {lc:g}h", [l0 / lc for l0, _ in pts], vals, "o-"))
        for l0, p in (pts[0], pts[-1]):
            s = stress_pdf(out, p, "sigma_xy", 3.0, start)
            if s is not None and lc == max(c for c, _ in plan["a"]):
                pdf_b.append({**s, "label": f"l_0/l = {l0 / lc:.2g}"})
    sc, pdf_d = [], []
    for rho0, style in ((1.0, "o-"), (0.9, "s--")):
        pts = [(lc, _point("shear", lc, l0, rho0)) for lc, l0 in plan["c"]]
        vals = [value(res[p], "eta_s_over_eta") for _, p in pts]
        for (lc, p), v in zip(pts, vals, strict=True):
            rows.append(
                Row(
                    f"c: eta/eta_in, l = {lc:g}h, l_0/l = 0.4, rho0 = {rho0:g}",
                    "independent of core size; higher at rho0 = 0.9",
                    v[0],
                    v[1],
                    f"z = {_z(v, OWN_ETA):+.1f} against 1.041 (rho0 = 1 fluid); "
                    f"core L_xy/gamma_dot = {_shear_rate(res[p]):.3f}",
                )
            )
            s = stress_pdf(
                out,
                _point("shear", lc, round(0.4 * lc, 2), rho0),
                "sigma_xy",
                3.0,
                start,
            )
            if s is not None:
                pdf_d.append(
                    {
                        **s,
                        "label": f"l = {lc:g}h, rho0 = {rho0:g}",
                        "style": "-" if rho0 == 1.0 else "--",
                    }
                )
        sc.append(series_of(f"rho0 = {rho0:g}", [lc for lc, _ in pts], vals, style))
    panels += [
        _panel("a: shear, buffer over core", "l_0 / l", "eta / eta_in", sa),
        _panel("b: sigma_xy/(eta_in gamma_dot)", "normalised stress", "PDF", pdf_b),
        _panel("c: shear, core size (l_0/l = 0.4)", "l / h", "eta / eta_in", sc),
        _panel("d: stress PDFs by core size", "normalised stress", "PDF", pdf_d),
    ]


def _panel(title: str, xlabel: str, ylabel: str, series: list) -> dict[str, Any]:
    hl = [[OWN_ETA[0], "fluid's own"]] if ylabel == "eta / eta_in" else []
    if ylabel.startswith("Trouton"):
        hl = [[4.0, "4"]]
    return {
        "title": title,
        "xlabel": xlabel,
        "ylabel": ylabel,
        "series": series,
        "hlines": hl,
    }


def core_rate_ratio(r: dict[str, Any]) -> float:
    """The core's measured extension rate over the imposed one,
    ``(L_xx - L_yy) / 2 / eps_dot`` (1 when the shell imposes fully; NaN
    without the fitted gradient)."""
    if "L_xx_measured" not in r or "L_yy_measured" not in r:
        return math.nan
    eps = float(base_config(PLANAR)["flow"]["epsilon_dot"])
    return 0.5 * (value(r, "L_xx_measured")[0] - value(r, "L_yy_measured")[0]) / eps


def _trouton(r: dict[str, Any]) -> tuple[tuple, tuple]:
    """``eta_E/eta_in`` against the imposed and against the core's rate."""
    t = value(r, "trouton_input")
    k = core_rate_ratio(r)
    return t, (t[0] / k, None if t[1] is None else t[1] / k)


def _rate_note(r: dict[str, Any], m: tuple, own4: tuple) -> str:
    """The core rate and the Trouton ratio against it, or why the point
    failed (an unstable run, say)."""
    if "failed" in r:
        return "failed: " + r["failed"].split(";")[0]
    return (
        f"core rate {core_rate_ratio(r):.3f} of the imposed; against "
        f"it {m[0]:.2f} (z = {_z(m, own4):+.1f} against 4 x 1.041)"
    )


def _trouton_rows(plan, res, rows, panels) -> None:
    """Panels e-f."""
    own4 = (4 * OWN_ETA[0], 4 * OWN_ETA[1])
    ve, vm = [], []
    for l_h, l0_h in plan["e"]:
        r = res[_point("planar", l_h, l0_h, 1.0)]
        v, m = _trouton(r)
        ve.append(v)
        vm.append(m)
        rows.append(
            Row(
                f"e: eta_E/eta_in, l = {l_h:g}h, l_0 = {l0_h:g}h",
                "4; buffers below 3h deviate",
                v[0],
                v[1],
                _rate_note(r, m, own4),
            )
        )
    vi, vs, vf = [], [], []
    for l_h in plan["f"]:
        r = res[_point("planar", l_h, 3.75, 1.0)]
        t, m = _trouton(r)
        s = value(res[_point("shear", l_h, 3.75, 1.0)], "eta_s_over_eta")
        ts = (
            m[0] / s[0],
            abs(m[0] / s[0]) * math.hypot((m[1] or 0) / m[0], (s[1] or 0) / s[0]),
        )
        vi.append(t)
        vf.append(m)
        vs.append(ts)
        rows.append(
            Row(
                f"f: eta_E/eta_in, l = {l_h:g}h, l_0 = 3.75h",
                "4 (~10 % above: potential part)",
                t[0],
                t[1],
                _rate_note(r, m, own4),
            )
        )
        rows.append(
            Row(
                f"f: eta_E/eta_s (core rate; eta_s measured in the same box), "
                f"l = {l_h:g}h",
                "4",
                ts[0],
                ts[1],
                f"z = {_z(ts, (4.0, 0.0)):+.1f} against 4",
            )
        )
    fx, ex = list(plan["f"]), [b for _, b in plan["e"]]
    panels += [
        _panel(
            f"e: Trouton ratio against buffer (l = {plan['e'][0][0]:g}h)",
            "l_0 / h",
            "Trouton eta_E/eta_in",
            [
                series_of("imposed rate", ex, ve, "o-"),
                series_of("core rate", ex, vm, "s--"),
            ],
        ),
        _panel(
            "f: Trouton ratio against core (l_0 = 3.75h)",
            "l / h",
            "Trouton ratio",
            [
                series_of("eta_E/eta_in, imposed rate", fx, vi, "o-"),
                series_of("eta_E/eta_in, core rate", fx, vf, "s--"),
                series_of("eta_E/eta_s, core rate", fx, vs, "^:"),
            ],
        ),
    ]


def _overhead_rows(rows: list[Row]) -> None:
    """The buffer's overhead at l_0 = 3.75h for the paper's core sizes."""
    for name in ("N0/N_core", "N0/N_total", "2l0/L_total"):
        lo, hi = overhead(25.0, 3.75)[name], overhead(4.0, 3.75)[name]
        fits = lo >= 0.15 and hi <= 0.55
        rows.append(
            Row(
                f"overhead {name}, l_0 = 3.75h, l = 25h (4h: {hi:.2f})",
                "20-50 % for buffers of ~3.75h, falling with core size",
                lo,
                None,
                "fits the paper's range"
                if fits
                else f"outside 20-50 % ({lo:.2f}-{hi:.2f})",
            )
        )


def run_fig4(quick: bool, out: Path, workers: int) -> ItemResult:
    """Panels a-f and the buffer's particle overhead."""
    plan = _plan(quick)
    res = run_points(_points(plan, quick), out, workers)
    start = 30 if quick else int(base_config(SHEAR)["measurement"]["equilibration"])
    rows: list[Row] = []
    panels: list[dict[str, Any]] = []
    _shear_rows(plan, res, rows, panels, out, start)
    _trouton_rows(plan, res, rows, panels)
    _overhead_rows(rows)
    failed = {n: r["failed"] for n, r in res.items() if "failed" in r}
    return ItemResult(rows, panels, {"failed": failed, "plan": plan})


ITEM = Item("fig4", "Fig. 4", "buffer and core size", SHEAR, run_fig4)

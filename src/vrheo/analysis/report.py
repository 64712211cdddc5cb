"""report.html: a self-contained page rebuilt from a run folder.

Reads only the files of the run folder (config.resolved.toml, manifest.json,
results.json, time_series.csv, profiles.h5, sweep_results.json) and never
re-simulates. The figures are PNGs from :mod:`vrheo.analysis.plots`, embedded
as base64 ``data:`` URIs, so the page can be mailed or archived alone.
"""

from __future__ import annotations

import base64
import html
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..io.checkpoint import atomic_write_text
from ..io.outputs import (
    CONFIG_NAME,
    MANIFEST_NAME,
    PROFILES_NAME,
    REPORT_NAME,
    RESULTS_NAME,
    SERIES_NAME,
    read_json,
    read_profiles,
    read_time_series,
)
from . import plots

SWEEP_RESULTS_NAME = "sweep_results.json"

_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;
padding:3px 8px;font-size:90%}th{background:#eee}img{max-width:100%}
code{background:#f4f4f4;padding:1px 3px}
"""


def format_value(value: float | None, error: float | None) -> str:
    """``value ± error`` with the error to 2 significant digits.

    Very small or large values share one power of ten: ``(3.91 ± 0.07)e-21``.
    """
    if value is None or not math.isfinite(value):
        return "n/a"
    if error is None or not math.isfinite(error) or error <= 0:
        return f"{value:.6g}"
    expo = math.floor(math.log10(abs(value))) if value != 0 else 0
    if -3 <= expo < 6:
        digits = max(0, 1 - math.floor(math.log10(error)))
        if digits == 0:  # error >= 10: 2 significant digits, no decimals
            return f"{value:.0f} ± {float(f'{error:.2g}'):.0f}"
        return f"{value:.{digits}f} ± {error:.{digits}f}"
    m, e = value / 10.0**expo, error / 10.0**expo
    digits = max(0, 1 - math.floor(math.log10(e))) if e > 0 else 3
    return f"({m:.{digits}f} ± {e:.{digits}f})e{expo:+03d}"


def _flatten(d: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def _table(rows: list[list[str]], header: list[str]) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
        for r in rows
    )
    return f"<table><tr>{h}</tr>{body}</table>"


def _img(png: bytes, alt: str) -> str:
    b64 = base64.b64encode(png).decode("ascii")
    return f'<p><img alt="{html.escape(alt)}" src="data:image/png;base64,{b64}"></p>'


def _physical(v: dict[str, Any]) -> str:
    p = v.get("physical")
    if not p or not p.get("unit"):
        return ""
    return f"{format_value(p['value'], p['error'])} {p['unit']}"


def _samples(v: dict[str, Any]) -> str:
    n, n_eff = v.get("n_samples", ""), v.get("n_eff")
    if isinstance(n_eff, int | float) and math.isfinite(n_eff):
        return f"{n} ({n_eff:.0f} independent)"
    return str(n)


def build_report(run_dir: str | Path) -> str:
    """The HTML text of the report of ``run_dir``."""
    run_dir = Path(run_dir)
    cfg: dict[str, Any] = {}
    if (run_dir / CONFIG_NAME).exists():
        cfg = tomllib.loads((run_dir / CONFIG_NAME).read_text())
    name = cfg.get("name", run_dir.name)
    parts = [f"<h1>vrheo report: {html.escape(str(name))}</h1>"]
    if cfg.get("description"):
        parts.append(f"<p>{html.escape(cfg['description'])}</p>")
    man = (
        read_json(run_dir / MANIFEST_NAME) if (run_dir / MANIFEST_NAME).exists() else {}
    )
    res = read_json(run_dir / RESULTS_NAME) if (run_dir / RESULTS_NAME).exists() else {}
    parts += _provenance_section(man) + _results_sections(res)
    dim = int(cfg.get("geometry", {}).get("dim", 2))
    series = None
    if (run_dir / SERIES_NAME).exists():
        series = read_time_series(run_dir / SERIES_NAME)
        eq = int(cfg.get("measurement", {}).get("equilibration", 0))
        parts += _series_sections(series, eq)
    if series is not None and "chain_theta" in series and series["step"].size:
        parts.append(_chains_section(series, res, cfg, dim))
    curves = res.get("protocol", {}).get("curves")
    if curves:
        png = plots.protocol_png(curves)
        if png is not None:
            kind = res["protocol"].get("numbers", {}).get("kind", "")
            parts.append(f"<h2>Time-dependent rheometry ({html.escape(kind)})</h2>")
            parts.append(_img(png, "protocol curves"))
    if (run_dir / PROFILES_NAME).exists():
        parts += _profile_sections(run_dir, series, res, cfg, dim)
    if (run_dir / SWEEP_RESULTS_NAME).exists():
        parts.append(_sweep_section(read_json(run_dir / SWEEP_RESULTS_NAME)))
    if cfg:
        parts.append("<h2>Configuration (resolved)</h2>")
        parts.append(
            _table([[k, json.dumps(v)] for k, v in _flatten(cfg)], ["key", "value"])
        )
    body = "\n".join(parts)
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>vrheo: {html.escape(str(name))}</title><style>{_CSS}</style>"
        f"</head><body>{body}</body></html>\n"
    )


def _provenance_section(man: dict[str, Any]) -> list[str]:
    """The manifest's provenance keys."""
    if not man:
        return []
    keys = (
        "status",
        "vrheo_version",
        "git_hash",
        "seed",
        "threads",
        "n_particles",
        "n_steps",
        "dt",
        "started",
        "resumed_at_steps",
    )
    return [
        "<h2>Provenance</h2>",
        _table([[k, man.get(k, "")] for k in keys if k in man], ["key", "value"]),
    ]


def _results_sections(res: dict[str, Any]) -> list[str]:
    """Results with their errors, performance and derived quantities."""
    parts: list[str] = []
    results = res.get("results", {})
    if results:
        parts.append("<h2>Results</h2>")
        rows = [
            [
                k,
                format_value(v.get("value"), v.get("error")),
                v.get("unit", ""),
                _physical(v),
                _samples(v),
                v.get("description", ""),
            ]
            for k, v in results.items()
        ]
        header = ["quantity", "value ± standard error", "unit", "physical units"]
        parts.append(_table(rows, [*header, "samples", "meaning"]))
        if not res.get("finished", True):
            parts.append("<p><b>The run is not finished</b> (results so far).</p>")
    if res.get("performance"):
        parts.append("<h2>Performance</h2>")
        parts.append(
            _table(
                [
                    [k, f"{v:.4g}" if isinstance(v, float) else v]
                    for k, v in res["performance"].items()
                ],
                ["key", "value"],
            )
        )
    if res.get("derived"):
        parts.append("<h2>Derived quantities</h2>")
        parts.append(
            _table([[k, v] for k, v in _flatten(res["derived"])], ["quantity", "value"])
        )
    return parts


def _series_sections(series: dict[str, np.ndarray] | None, eq: int) -> list[str]:
    """Time series and stress probability densities."""
    if not series or not series["step"].size:
        return []
    cols = [
        c for c in series if c not in ("step", "time") and not c.startswith("chain_")
    ]
    stress_cols = [c for c in ("sigma_xy", "sigma_xx", "sigma_yy") if c in series]
    return [
        "<h2>Time series</h2>",
        _img(plots.time_series_png(series, cols, eq), "time series"),
        "<h2>Stress probability densities</h2>",
        _img(
            plots.stress_histogram_png(series, stress_cols, eq),
            "stress probability densities",
        ),
    ]


def _profile_sections(
    run_dir: Path,
    series: dict[str, np.ndarray] | None,
    res: dict[str, Any],
    cfg: dict[str, Any],
    dim: int,
) -> list[str]:
    """Profiles, the Trouton profile, the tracer droplet and the velocity map."""
    prof, attrs = read_profiles(run_dir / PROFILES_NAME)
    parts = [
        f"<h2>Profiles across {html.escape(str(attrs.get('axis')))}</h2>",
        f"<p>{attrs.get('n_samples')} samples.</p>",
    ]
    target = prof.get("target_velocity")
    axis = str(attrs.get("axis", "y"))
    parts.append(_img(plots.profiles_png(prof, axis, dim, target), "profiles"))
    if "trouton_input" in prof:
        parts.append("<h2>Trouton ratio profile</h2>")
        png = plots.trouton_profile_png(
            prof["bin_centres"], prof["trouton_input"], axis
        )
        parts.append(_img(png, "Trouton ratio profile"))
    if "tracer/snapshots" in prof and series is not None and "tracer_D" in series:
        parts.append("<h2>Tracer droplet</h2>")
        flow = cfg.get("flow", {})
        eps = (
            flow.get("epsilon_dot")
            if flow.get("preset") == ("planar_extension")
            else None
        )
        dt = float(res.get("dt", 0.0)) or None
        st = np.asarray(prof["tracer/steps"], dtype=float)
        png = plots.tracer_png(
            series["time"],
            series["tracer_D"],
            prof["tracer/snapshots"],
            st * dt if dt else None,
            eps,
        )
        parts.append(_img(png, "tracer droplet"))
    if "map/velocity" in prof and int(np.prod(prof["map/shape"][:2])) >= 4:
        parts.append("<h2>Velocity field of the measured region</h2>")
        png = plots.velocity_map_png(
            prof["map/centres"],
            prof["map/shape"],
            prof["map/velocity"],
            prof.get("map/target_velocity"),
        )
        parts.append(_img(png, "velocity map"))
    return parts


def _chains_section(
    series: dict[str, np.ndarray], res: dict[str, Any], cfg: dict[str, Any], dim: int
) -> str:
    """Chain orientation and stretch against time, angle and bond-length
    distributions (the paper's Fig. 12)."""
    summary = res.get("chains") or {}
    ch = cfg.get("fluid", {}).get("chains", {})
    dt = float(res.get("dt", 0.0) or 0.0)
    eq = int(cfg.get("measurement", {}).get("equilibration", 0))

    def hist(key: str):
        h = summary.get(key)
        if not h or not h.get("n_samples"):
            return None
        return np.asarray(h["bin_centres"]), np.asarray(h["density"])

    png = plots.chains_png(
        series["time"],
        series["chain_theta"],
        series["chain_R2"],
        equilibration_time=eq * dt if dt else None,
        r2_reference=ch.get("R2_reference"),
        theta_hist=hist("theta_histogram"),
        bond_hist=hist("bond_length_histogram"),
        lambda_max=summary.get("lambda_max"),
        dim=dim,
    )
    where = "core" if summary.get("region") == "core" else "whole box"
    text = (
        f"{summary.get('n_chains', '?')} chains of N = {summary.get('N', '?')} "
        f"beads ({summary.get('n_solvent', '?')} solvent particles); statistics "
        f"of the chains whose centre is in the measured region ({where}); "
        f"orientation to {summary.get('direction', [1, 0, 0])}. Grey: "
        "equilibration (not averaged; the histograms hold production samples)."
    )
    parts = [
        "<h2>Chain orientation and stretch</h2>",
        f"<p>{html.escape(text)}</p>",
        _img(png, "chain orientation and stretch"),
    ]
    tensor = summary.get("conformation_tensor")
    if tensor:
        rows = [
            ["xyz"[a], *(f"{tensor[a][b]:.5g}" for b in range(dim))] for a in range(dim)
        ]
        parts.append("<p>Conformation tensor &lt;R R&gt; (production mean):</p>")
        parts.append(_table(rows, ["", *"xyz"[:dim]]))
    return "\n".join(parts)


def _sweep_section(sweep: dict[str, Any]) -> str:
    parts = ["<h2>Sweep</h2>"]
    table = sweep.get("table", [])
    axes = list(sweep.get("axes", {}))
    qty = sweep.get("main_quantity", "")
    rows = []
    for row in table:
        r = [row.get("member", "")] + [row["overrides"].get(a, "") for a in axes]
        v = row.get("results", {}).get(qty, {})
        r.append(format_value(v.get("value"), v.get("error")))
        rows.append(r)
    parts.append(_table(rows, ["member", *axes, qty]))
    curve = sweep.get("flow_curve")
    if curve and (curve.get("x") or curve.get("series")):
        parts.append(_img(plots.flow_curve_png(curve), "flow curve"))
    curves = sweep.get("curves") or {}
    rheo = [c for q, c in curves.items() if q != qty and not q.startswith("chain_")]
    if rheo:
        parts.append("<h3>Rheology against the rate</h3>")
        parts.append(_img(plots.curves_png(rheo), "rheology against the rate"))
    chain = [c for q, c in curves.items() if q.startswith("chain_")]
    if chain:
        parts.append("<h3>Chain orientation and stretch against the rate</h3>")
        parts.append(
            _img(plots.curves_png(chain), "chain orientation and stretch against rate")
        )
    return "\n".join(parts)


def write_report(run_dir: str | Path) -> Path:
    """Write ``run_dir/report.html`` (atomically) and return its path."""
    run_dir = Path(run_dir)
    path = run_dir / REPORT_NAME
    atomic_write_text(path, build_report(run_dir))
    return path

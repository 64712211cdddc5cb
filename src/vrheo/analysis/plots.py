"""Figure builders for reports (the only module that imports matplotlib).

Every builder takes plain arrays/dicts (as read back from a run folder) and
returns PNG bytes rendered with the non-interactive Agg backend, so reports
can be rebuilt on a headless machine without re-simulating.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

_AXIS_NAMES = "xyz"


def _figure(n_panels: int, ncols: int = 2, size: float = 3.2):
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure

    ncols = min(ncols, n_panels)
    nrows = (n_panels + ncols - 1) // ncols
    fig = Figure(figsize=(size * 1.4 * ncols, size * nrows), layout="constrained")
    axes = [fig.add_subplot(nrows, ncols, k + 1) for k in range(n_panels)]
    return fig, axes


def _legend(ax) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def time_series_png(
    series: dict[str, np.ndarray],
    columns: Sequence[str],
    equilibration_step: int = 0,
    labels: dict[str, str] | None = None,
) -> bytes:
    """One panel per column against the step; the equilibration part is grey."""
    labels = labels or {}
    cols = [c for c in columns if c in series]
    fig, axes = _figure(max(len(cols), 1))
    step = series.get("step", np.arange(len(next(iter(series.values())))))
    for ax, c in zip(axes, cols, strict=False):
        y = np.asarray(series[c])
        eq = step <= equilibration_step
        ax.plot(step[eq], y[eq], color="0.7", lw=0.8, label="equilibration")
        ax.plot(step[~eq], y[~eq], color="C0", lw=0.8, label="production")
        if (~eq).any():
            ax.axhline(
                float(np.mean(y[~eq])), color="C3", lw=1.0, ls="--", label="mean"
            )
        ax.set_xlabel("step")
        ax.set_ylabel(labels.get(c, c))
    if cols:
        _legend(axes[0])
    return _png(fig)


def profiles_png(
    profiles: dict[str, np.ndarray],
    axis: str = "y",
    dim: int = 2,
    target_velocity: np.ndarray | None = None,
) -> bytes:
    """Density, temperature, velocity and shear-stress profiles across ``axis``.

    ``target_velocity`` (n_bins, 3), if given, is drawn dashed against the
    measured velocity (the imposed field).
    """
    x = np.asarray(profiles["bin_centres"])
    panels = [("number_density", "number density n"), ("kT", "kT (peculiar)")]
    fig, axes = _figure(4)
    for ax, (key, lab) in zip(axes[:2], panels, strict=True):
        if key in profiles:
            ax.plot(x, profiles[key], "o-", ms=3)
        ax.set_xlabel(axis)
        ax.set_ylabel(lab)
    ax = axes[2]
    if "velocity" in profiles:
        v = np.asarray(profiles["velocity"])
        for c in range(dim):
            ax.plot(x, v[:, c], "o-", ms=3, label=f"v_{_AXIS_NAMES[c]}")
            if target_velocity is not None:
                ax.plot(
                    x,
                    target_velocity[:, c],
                    "--",
                    color=f"C{c}",
                    lw=1,
                    label=f"target v_{_AXIS_NAMES[c]}",
                )
        _legend(ax)
    ax.set_xlabel(axis)
    ax.set_ylabel("velocity")
    ax = axes[3]
    if "stress_total" in profiles or "stress" in profiles:
        s = (
            np.asarray(profiles["stress_total"])
            if "stress_total" in profiles
            else np.asarray(profiles["stress"]).sum(axis=1)
        )
        ax.plot(x, s[:, 0, 1], "o-", ms=3, label="sigma_xy")
        ax.plot(x, s[:, 0, 0] - s[:, 1, 1], "s-", ms=3, label="sigma_xx - sigma_yy")
        _legend(ax)
    ax.set_xlabel(axis)
    ax.set_ylabel("stress")
    return _png(fig)


def trouton_profile_png(
    x: np.ndarray, trouton: np.ndarray, axis: str = "x", reference: float = 4.0
) -> bytes:
    """Trouton ratio per slab against position (the paper's Fig. 7b)."""
    fig, axes = _figure(1, 1, size=3.4)
    ax = axes[0]
    ax.plot(x, trouton, "o-", ms=4, label="(sigma_xx - sigma_yy)/(eps_dot eta)")
    ax.axhline(reference, color="0.5", ls="--", lw=1, label=f"Newtonian {reference:g}")
    ax.set_xlabel(axis)
    ax.set_ylabel("Trouton ratio")
    _legend(ax)
    return _png(fig)


def velocity_map_png(
    centres: np.ndarray,
    shape: Sequence[int],
    velocity: np.ndarray,
    target: np.ndarray | None = None,
) -> bytes:
    """Streamlines of the measured core velocity against the imposed field
    (the paper's Figs. 8-9); colour: the local error |v - v_bar| (2D maps;
    for 3D the central z slice)."""
    shape = [int(n) for n in shape]
    nx, ny = shape[0], shape[1]
    c = np.asarray(centres).reshape(*shape, 3)
    v = np.nan_to_num(np.asarray(velocity)).reshape(*shape, 3)
    t = None if target is None else np.asarray(target).reshape(*shape, 3)
    if len(shape) == 3:
        k = shape[2] // 2
        c, v = c[:, :, k], v[:, :, k]
        t = None if t is None else t[:, :, k]
    X, Y = c[:, 0, 0], c[0, :, 1]
    fig, axes = _figure(2, 2, size=3.4)
    for ax, field, title in ((axes[0], v, "measured"), (axes[1], t, "imposed")):
        if field is None:
            ax.set_visible(False)
            continue
        U, V = field[:, :, 0].T, field[:, :, 1].T
        speed = np.hypot(U, V)
        if nx >= 2 and ny >= 2 and np.any(speed > 0):
            ax.streamplot(X, Y, U, V, color="k", density=0.8, linewidth=0.7)
        if title == "measured" and t is not None:
            err = np.hypot(v[:, :, 0] - t[:, :, 0], v[:, :, 1] - t[:, :, 1]).T
            m = ax.pcolormesh(X, Y, err, shading="nearest", cmap="viridis")
            fig.colorbar(m, ax=ax, label="|v - v_bar|")
        ax.set_title(title)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_aspect("equal")
    return _png(fig)


def stress_histogram_png(
    series: dict[str, np.ndarray], columns: Sequence[str], start_step: int = 0
) -> bytes:
    """Probability densities of stress components over the production samples
    (the paper's Figs. 4b, 5, 6)."""
    cols = [c for c in columns if c in series]
    fig, axes = _figure(1, 1, size=3.6)
    ax = axes[0]
    keep = np.asarray(series["step"]) > start_step
    for c in cols:
        y = np.asarray(series[c])[keep]
        if y.size > 1:
            ax.hist(
                y,
                bins=max(10, min(60, y.size // 10)),
                density=True,
                histtype="step",
                label=c,
            )
    ax.set_xlabel("stress")
    ax.set_ylabel("probability density")
    if cols:
        _legend(ax)
    return _png(fig)


def curve_series(curve: dict) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """``(label, x, value, error)`` of each series of a sweep curve: its
    ``series`` entries (other sweep axes varying), else its own points."""
    parts = curve.get("series") or [dict(curve, label="")]
    return [
        (
            str(p.get("label", "")),
            np.asarray(p["x"], dtype=float),
            np.asarray(p["value"], dtype=float),
            np.asarray(p["error"], dtype=float),
        )
        for p in parts
    ]


def _curve_panel(ax, curve: dict, fmt: str, ylabel: str, ref_label: str) -> None:
    parts = curve_series(curve)
    for label, x, v, e in parts:
        ax.errorbar(x, v, yerr=e, fmt=fmt, ms=4, capsize=3, label=label or None)
    if curve.get("reference") is not None:
        ax.axhline(curve["reference"], color="0.5", ls="--", lw=1, label=ref_label)
    if len(parts) > 1 or curve.get("reference") is not None:
        _legend(ax)
    xs = np.concatenate([x for _, x, _, _ in parts]) if parts else np.array([])
    if xs.size > 1 and np.all(xs > 0):
        ax.set_xscale("log")
    ax.set_xlabel(curve.get("x_name", "rate"))
    ax.set_ylabel(ylabel)


def flow_curve_png(curve: dict) -> bytes:
    """The sweep's main quantity against the rate with error bars (Fig. 11),
    one series per value of the other sweep axes."""
    fig, axes = _figure(1, 1, size=3.6)
    _curve_panel(axes[0], curve, "o", curve.get("quantity", "eta_s"), "input")
    return _png(fig)


def tracer_png(
    time: np.ndarray,
    deformation: np.ndarray,
    snapshots: np.ndarray | None = None,
    snapshot_times: np.ndarray | None = None,
    eps_dot: float | None = None,
) -> bytes:
    """Shape of a tracer droplet over time and its deformation (paper Fig. 7a).

    Left: the tracer particles (about their centre) at a few times; right:
    ``D = (a - b)/(a + b)`` against time, with ``tanh(eps_dot t)`` (a material
    circle at the stagnation point of planar extension) when ``eps_dot``.
    """
    fig, axes = _figure(2, 2, size=3.4)
    ax = axes[0]
    if snapshots is not None and len(snapshots):
        for k, snap in enumerate(snapshots):
            lab = f"t = {snapshot_times[k]:.3g}" if snapshot_times is not None else None
            ax.plot(snap[:, 0], snap[:, 1], ".", ms=2, label=lab)
        ax.set_aspect("equal")
        _legend(ax)
    ax.set_xlabel("x - x_c")
    ax.set_ylabel("y - y_c")
    ax.set_title("tracer droplet")
    ax = axes[1]
    ax.plot(time, deformation, "-", lw=1, label="measured")
    if eps_dot:
        ax.plot(
            time,
            np.tanh(abs(eps_dot) * np.asarray(time)),
            "--",
            color="0.4",
            label="tanh(eps_dot t)",
        )
    ax.set_xlabel("time")
    ax.set_ylabel("deformation (a-b)/(a+b)")
    _legend(ax)
    return _png(fig)


def chains_png(
    time: np.ndarray,
    theta: np.ndarray,
    r2: np.ndarray,
    equilibration_time: float | None = None,
    r2_reference: float | None = None,
    theta_hist: tuple[np.ndarray, np.ndarray] | None = None,
    bond_hist: tuple[np.ndarray, np.ndarray] | None = None,
    lambda_max: float | None = None,
    dim: int = 2,
) -> bytes:
    """Chain orientation and stretch (the paper's Fig. 12).

    Panels: ``<theta>`` [deg] against time (isotropic reference: 45 deg in 2D,
    57.3 deg in 3D); ``<R^2>/<R^2>_0`` (or ``<R^2>`` without a reference)
    against time; the probability density of the per-chain angle (isotropic:
    uniform in 2D, ``sin theta`` in 3D) and of the bond length (with
    ``lambda_max``). ``theta_hist`` / ``bond_hist`` are ``(centres, density)``
    with the angle in radians. NaN samples (no chain in the region) are gaps.
    """
    n = 2 + (theta_hist is not None) + (bond_hist is not None)
    fig, axes = _figure(n)
    t = np.asarray(time, dtype=float)
    iso = 45.0 if dim == 2 else float(np.degrees(1.0))
    ax = axes[0]
    ax.plot(t, np.degrees(np.asarray(theta, dtype=float)), "-", lw=0.9)
    ax.axhline(iso, color="0.5", ls="--", lw=1, label=f"isotropic {iso:.3g} deg")
    ax.set_xlabel("time")
    ax.set_ylabel("<theta> [deg]")
    ax = axes[1]
    y = np.asarray(r2, dtype=float)
    if r2_reference:
        ax.plot(t, y / r2_reference, "-", lw=0.9, color="C1")
        ax.axhline(1.0, color="0.5", ls="--", lw=1, label="no flow")
        ax.set_ylabel("<R^2> / <R^2>_0")
    else:
        ax.plot(t, y, "-", lw=0.9, color="C1")
        ax.set_ylabel("<R^2>")
    ax.set_xlabel("time")
    for a in axes[:2]:
        if equilibration_time is not None and equilibration_time > 0:
            a.axvspan(t.min(initial=0.0), equilibration_time, color="0.9", lw=0)
        _legend(a)
    k = 2
    if theta_hist is not None:
        ax = axes[k]
        k += 1
        c, d = (np.asarray(v, dtype=float) for v in theta_hist)
        w = np.degrees(c[1] - c[0]) if c.size > 1 else 1.0
        ax.bar(np.degrees(c), d * np.pi / 180.0, width=w, color="C0", alpha=0.7)
        x = np.linspace(0.0, 0.5 * np.pi, 91)
        ref = np.full_like(x, 2.0 / np.pi) if dim == 2 else np.sin(x)
        ax.plot(
            np.degrees(x), ref * np.pi / 180.0, "--", color="0.4", label="isotropic"
        )
        ax.set_xlabel("theta [deg]")
        ax.set_ylabel("probability density [1/deg]")
        _legend(ax)
    if bond_hist is not None:
        ax = axes[k]
        c, d = (np.asarray(v, dtype=float) for v in bond_hist)
        w = c[1] - c[0] if c.size > 1 else 1.0
        ax.bar(c, d, width=w, color="C2", alpha=0.7)
        if lambda_max:
            ax.axvline(lambda_max, color="C3", ls="--", lw=1, label="lambda_max")
        ax.set_xlabel("bond length")
        ax.set_ylabel("probability density")
        _legend(ax)
    return _png(fig)


def curves_png(curves: Sequence[dict]) -> bytes:
    """One panel per sweep curve (``x_name``, ``quantity``, ``reference`` and
    points or ``series``) against the rate, with error bars (flow curves,
    chain statistics)."""
    fig, axes = _figure(max(len(curves), 1))
    for ax, cv in zip(axes, curves, strict=False):
        _curve_panel(ax, cv, "o-", cv.get("quantity", ""), "reference")
    return _png(fig)


#: (x column, y column, x label, y label, log-x) of each protocol curve panel
_PROTOCOL_PANELS = {
    "eta_plus": [("strain", "eta_plus", "strain", "eta+", False)],
    "eta_E_plus": [("strain", "eta_E_plus", "Hencky strain", "eta_E+", False)],
    "eta_minus": [("time_since_stop", "eta_minus", "t - t_stop", "eta-", False)],
    "relaxation_modulus": [("time_since_pulse", "G", "t - tau_p", "G(t)", False)],
    "compliance": [("time", "J", "t", "J(t)", False)],
    "rate": [("time", "rate", "t", "imposed rate", False)],
    "lissajous": [
        ("strain", "stress", "strain", "stress (elastic Lissajous)", False),
        ("rate", "stress", "rate", "stress (viscous Lissajous)", False),
    ],
    "moduli_per_cycle": [
        ("cycle", "G_prime", "cycle", "G'", False),
        ("cycle", "G_double_prime", "cycle", "G''", False),
    ],
    "green_kubo_G": [
        ("time", "G", "lag t", "G(t) (Green-Kubo)", True),
        ("time", "eta_running", "lag t", "int_0^t G dt'", True),
    ],
    "green_kubo_moduli": [
        ("omega", "G_prime", "omega", "G' (Green-Kubo)", True),
        ("omega", "G_double_prime", "omega", "G'' (Green-Kubo)", True),
    ],
}


def protocol_png(curves: dict[str, dict[str, list[float]]]) -> bytes | None:
    """The curves of a time-dependent protocol or of Green-Kubo (results.json
    ``protocol.curves``), one panel each, with their error bars; None when
    there is nothing to draw."""
    panels = [
        (name, spec)
        for name, specs in _PROTOCOL_PANELS.items()
        if name in curves
        for spec in specs
        if spec[0] in curves[name] and spec[1] in curves[name]
    ]
    if not panels:
        return None
    fig, axes = _figure(len(panels))
    for ax, (name, (xc, yc, xl, yl, logx)) in zip(axes, panels, strict=True):
        c = curves[name]
        x, y = np.asarray(c[xc], float), np.asarray(c[yc], float)
        err = c.get(f"{yc}_error")
        if err is not None:
            ax.errorbar(x, y, yerr=np.asarray(err, float), fmt="o-", ms=3, lw=1)
        else:
            ax.plot(x, y, "-", lw=1)
        if logx and np.all(x[1:] > 0):
            ax.set_xscale("log")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.axhline(0.0, color="0.7", lw=0.5)
    return _png(fig)


def panels_png(panels: Sequence[dict]) -> bytes:
    """A figure of data panels (the paper-reproduction figures).

    Each panel: ``title``, ``xlabel``, ``ylabel``, optional ``xlog`` /
    ``ylog``, ``series`` (each ``label``, ``x``, ``y``, optional ``yerr``
    and ``style``: a matplotlib format such as ``"o-"``), ``hlines`` and
    ``vlines`` (``[y, label]`` and ``[x, label]`` pairs, drawn dashed).
    """
    from matplotlib.ticker import NullFormatter

    fig, axes = _figure(len(panels), ncols=2)
    for ax, p in zip(axes, panels, strict=True):
        for s in p.get("series", []):
            x = np.asarray(s["x"], dtype=float)
            y = np.asarray(s["y"], dtype=float)
            err = s.get("yerr")
            style = s.get("style", "o-")
            if err is not None:
                ax.errorbar(x, y, yerr=np.asarray(err, dtype=float), fmt=style,
                            ms=3, capsize=2, label=s.get("label"))  # fmt: skip
            else:
                ax.plot(x, y, style, ms=3, label=s.get("label"))
        for y, label in p.get("hlines", []):
            ax.axhline(y, ls="--", lw=0.8, color="0.4", label=label)
        for x, label in p.get("vlines", []):
            ax.axvline(x, ls="--", lw=0.8, color="0.4", label=label)
        if p.get("xlog"):
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # no crowded labels
        if p.get("ylog"):
            ax.set_yscale("log")
        ax.set_title(p.get("title", ""), fontsize=9)
        ax.set_xlabel(p.get("xlabel", ""))
        ax.set_ylabel(p.get("ylabel", ""))
        _legend(ax)
    return _png(fig)

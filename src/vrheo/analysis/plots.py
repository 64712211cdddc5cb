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
    if "stress" in profiles:
        s = np.asarray(profiles["stress"]).sum(axis=1)  # total over parts
        ax.plot(x, s[:, 0, 1], "o-", ms=3, label="sigma_xy")
        ax.plot(x, s[:, 0, 0] - s[:, 1, 1], "s-", ms=3, label="sigma_xx - sigma_yy")
        _legend(ax)
    ax.set_xlabel(axis)
    ax.set_ylabel("stress")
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


def flow_curve_png(
    rates: np.ndarray,
    values: np.ndarray,
    errors: np.ndarray,
    xlabel: str = "rate",
    ylabel: str = "eta_s",
    reference: float | None = None,
) -> bytes:
    """Viscosity (or any result) against the rate with error bars (Fig. 11)."""
    fig, axes = _figure(1, 1, size=3.6)
    ax = axes[0]
    ax.errorbar(rates, values, yerr=errors, fmt="o", capsize=3)
    if reference is not None:
        ax.axhline(reference, color="0.5", ls="--", lw=1, label="input")
        _legend(ax)
    if np.all(np.asarray(rates) > 0) and len(rates) > 1:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return _png(fig)

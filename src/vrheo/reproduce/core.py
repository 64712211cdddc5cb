"""The paper-reproduction suite: items, their points, and what they write.

An item reproduces one figure of the paper through vrheo's own
boundary-condition rheometer. It starts from a base experiment file shipped
in ``vrheo/reproduce/files/`` (a user can copy and run it with ``vrheo
run``), varies its keys point by point, runs every point (in parallel on a
local Dask cluster when there are several workers), and writes into its
folder:

* ``table.json`` / ``table.md``: each quantity the paper states or plots,
  the paper's value (as the paper gives it), vrheo's value with its standard
  error, and a note on the agreement or on the cause of a difference;
* ``figure.png`` (when matplotlib is installed) from ``panels`` in
  ``table.json``, so the figure can be redrawn without re-simulating;
* ``points/<name>/``: the run folder of every point.

``quick`` variants run tiny versions of the same points (under a minute, in
CI); their numbers check the pipeline, not the physics.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..io.checkpoint import atomic_write_text


@dataclass
class Row:
    """One line of an item's table: the paper's value against vrheo's."""

    quantity: str
    paper: str
    value: float
    error: float | None
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "quantity": self.quantity,
            "paper": self.paper,
            "value": self.value,
            "error": self.error,
            "note": self.note,
        }


@dataclass
class ItemResult:
    """What an item reports: its table, figure panels and raw numbers."""

    rows: list[Row]
    panels: list[dict[str, Any]]
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Item:
    """A paper figure reproduced by ``run(quick, out, workers)``."""

    name: str
    figure: str
    title: str
    base_file: str
    run: Callable[[bool, Path, int], ItemResult]


def base_config(file_name: str) -> dict[str, Any]:
    """The base experiment file ``vrheo/reproduce/files/<file_name>`` as a
    mapping (a fresh copy)."""
    text = resources.files("vrheo.reproduce").joinpath("files", file_name).read_text()
    return tomllib.loads(text)


def with_keys(base: dict[str, Any], keys: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``base`` with dotted ``keys`` set (``"fluid.eta": 10``)."""
    out = copy.deepcopy(base)
    for dotted, value in keys.items():
        *path, last = dotted.split(".")
        node = out
        for p in path:
            node = node.setdefault(p, {})
        node[last] = value
    return out


def run_points(
    points: dict[str, dict[str, Any]], out: Path, workers: int
) -> dict[str, dict[str, Any]]:
    """Run every experiment mapping of ``points`` into ``out/points/<name>``
    (finished points are kept; interrupted ones resume); their results by
    name (``{quantity: {value, error, ...}}``). A failed point (say, an
    unstable run) gives ``{"failed": message}``: a result of the item, which
    reports it, not an error of the suite."""
    from ..experiment.sweep import local_cluster, run_sweep_member

    folder = out / "points"
    folder.mkdir(parents=True, exist_ok=True)
    names = list(points)
    if workers > 1 and len(names) > 1:
        from dask.distributed import Client

        with local_cluster(min(workers, len(names))) as cluster, Client(cluster) as c:
            futs = [
                c.submit(run_sweep_member, points[n], str(folder / n), pure=False)
                for n in names
            ]
            rows = c.gather(futs)
    else:
        rows = [run_sweep_member(points[n], str(folder / n)) for n in names]
    return {
        n: r["results"] if r["status"] == "finished" else {"failed": r["error"]}
        for n, r in zip(names, rows, strict=True)
    }


def value(results: dict[str, Any], key: str) -> tuple[float, float | None]:
    """``(value, error)`` of one reported quantity (NaN for a failed point)."""
    if "failed" in results:
        return math.nan, math.nan
    q = results[key]
    return float(q["value"]), (None if q["error"] is None else float(q["error"]))


def write_item(item: Item, result: ItemResult, out: Path, quick: bool) -> list[Path]:
    """Write ``table.json``, ``table.md`` and ``figure.png`` (with
    matplotlib); the paths written."""
    from .. import __version__
    from ..extras import available

    doc = {
        "item": item.name,
        "figure": item.figure,
        "title": item.title,
        "quick": quick,
        "vrheo": __version__,
        "rows": [r.as_dict() for r in result.rows],
        "panels": result.panels,
        "data": result.data,
    }
    paths = [out / "table.json", out / "table.md"]
    atomic_write_text(paths[0], json.dumps(doc, indent=1, default=float) + "\n")
    atomic_write_text(paths[1], table_markdown(item, result.rows, quick))
    if available("matplotlib"):
        from ..analysis.plots import panels_png

        (out / "figure.png").write_bytes(panels_png(result.panels))
        paths.append(out / "figure.png")
    return paths


def table_markdown(item: Item, rows: Sequence[Row], quick: bool) -> str:
    """The table of an item as markdown."""
    from ..analysis.report import format_value

    head = f"### {item.figure}: {item.title}"
    if quick:
        head += " (quick variant: a pipeline check, not the physics)"
    lines = [head, "", "| quantity | paper | vrheo | note |", "|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r.quantity} | {r.paper} | {format_value(r.value, r.error)} "
            f"| {r.note} |"
        )
    return "\n".join(lines) + "\n"


def mean_sem(values: Sequence[float]) -> tuple[float, float | None]:
    """Mean and standard error over replicas (None for one replica)."""
    import numpy as np

    from ..measure.statistics import block_mean

    m = block_mean(np.asarray(values, dtype=float))
    return m.mean, (m.sem if m.n > 1 else None)


def point_series(out: Path, point: str) -> dict[str, Any]:
    """The time series of a point (``points/<point>/time_series.csv``;
    empty when the point failed or wrote none)."""
    from ..io.outputs import SERIES_NAME, read_time_series

    path = out / "points" / point / SERIES_NAME
    return read_time_series(path) if path.exists() else {}


def stress_pdf(
    out: Path, point: str, column: str, scale: float, start: int, bins: int = 30
) -> dict[str, Any] | None:
    """A panel series: the probability density of ``column / scale`` over a
    point's samples after step ``start`` (paper Figs. 4b, 4d, 5, 6: the
    distribution of the normalised core stress). None without samples."""
    import numpy as np

    ts = point_series(out, point)
    if column not in ts:
        return None
    x = ts[column][ts["step"] > start] / scale
    if x.size < 2:
        return None
    dens, edges = np.histogram(x, bins=bins, density=True)
    return {
        "x": (0.5 * (edges[1:] + edges[:-1])).tolist(),
        "y": dens.tolist(),
        "style": "-",
    }


#: the paper's core velocity error (its Figs. 3c, 8, 9: "of order 1e-2")
PAPER_L2 = 1e-2


def l2_curve(out: Path, point: str) -> dict[str, Any] | None:
    """A point's core L2 error against the number of samples (results.json
    ``velocity_l2_by_samples``), None when absent."""
    from ..experiment.results import L2_CURVE

    path = out / "points" / point / "results.json"
    return json.loads(path.read_text()).get(L2_CURVE) if path.exists() else None


def l2_rows(label: str, r: dict, curve: dict | None) -> list[Row]:
    """The core error of one point: total, systematic part, and (when the
    systematic part is below it) the samples that would bring the total to
    the paper's 1e-2. ``curve``: the point's :func:`l2_curve`."""
    e, se = value(r, "velocity_l2_error")
    sys_ = value(r, "velocity_l2_systematic")[0]
    noise = value(r, "velocity_l2_noise")[0]
    n = curve["n_samples"][-1] if curve else math.nan
    rows = [
        Row(
            f"{label}: core L2 velocity error",
            "~1e-2",
            e,
            se,
            f"thermal noise {noise:.3g} of it, after {n:g} samples",
        ),
        Row(
            f"{label}: systematic part sqrt(E^2 - noise^2)",
            "~1e-2",
            sys_,
            None,
            "agrees" if sys_ <= 2 * PAPER_L2 else "above 2e-2",
        ),
    ]
    if sys_ < PAPER_L2:  # the noise falls as 1/sqrt(samples)
        need = n * noise**2 / (PAPER_L2**2 - sys_**2)
        rows.append(
            Row(
                f"{label}: samples for a total error of 1e-2",
                "(not stated)",
                need,
                None,
                "the thermal noise falls as 1/sqrt(samples)",
            )
        )
    return rows


def ratio_with_error(
    a: tuple[float, float | None], b: tuple[float, float | None]
) -> tuple[float, float]:
    """``a/b`` of two independent ``(value, error)`` estimates with its
    first-order error (NaN when either is not finite or ``b`` is 0)."""
    if not (math.isfinite(a[0]) and math.isfinite(b[0])) or b[0] == 0:
        return math.nan, math.nan
    r = a[0] / b[0]
    return r, abs(r) * math.hypot((a[1] or 0.0) / a[0], (b[1] or 0.0) / b[0])


def seed_mean(vals: Sequence[tuple[float, float | None]]) -> tuple[float, float]:
    """Mean over seeds of ``(value, error)`` estimates, the errors combined
    as independent (NaN when one is missing)."""
    m = sum(v for v, _ in vals) / len(vals)
    return m, math.sqrt(sum((e or math.nan) ** 2 for _, e in vals)) / len(vals)


def against_reference(
    a: tuple[float, float | None], b: tuple[float, float | None]
) -> str:
    """``a`` against the reference ``b``: the relative difference, z and the
    verdict, agreement being within 5 % or 2 combined standard errors."""
    if not (math.isfinite(a[0]) and math.isfinite(b[0])):
        return "not compared (a point failed)"
    se = math.hypot(a[1] or 0.0, b[1] or 0.0)
    z = (a[0] - b[0]) / se if se > 0 else math.inf
    rel = (a[0] - b[0]) / abs(b[0]) if b[0] else math.inf
    ok = abs(z) <= 2 or abs(rel) <= 0.05
    return f"{100 * rel:+.1f} %, z = {z:+.1f}: {'agrees' if ok else 'differs'}"


def series_of(label: str, x: list, vals: list, style: str) -> dict[str, Any]:
    """A panel series from ``(value, error)`` pairs."""
    return {
        "label": label,
        "x": x,
        "y": [v for v, _ in vals],
        "yerr": [e for _, e in vals],
        "style": style,
    }

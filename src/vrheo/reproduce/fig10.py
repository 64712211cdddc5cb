"""Paper Fig. 10: density and temperature next to a closed wall and next to
an open face, through the boundary condition.

Both cases impose the same stagnation flow ``v = eps_dot (x - x_c, -(y -
y_c))`` with the stagnation line on the core's bottom face: once on the
surface of a wall of frozen particles (closed: no particle crosses it), once
with no wall (open: the imposed normal velocity vanishes on the face, and
particles cross it by diffusion, the permeable-membrane case). The item
reads the slab profiles across the face (``profiles.h5``) and reports the
density and temperature next to the face against the core's bulk and the
target ``kT``, the largest deviation across the core, and the normal
velocity next to the face. The paper keeps the density fluctuations within
5 %. With ``gsd`` installed each point also writes its trajectory every
sample, from which the item counts the particles that cross the face
between consecutive frames (inside the core's width): none can cross the
wall, and across the open face the crossings up and down balance.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..extras import available
from .core import Item, ItemResult, Row, base_config, mean_sem, run_points, with_keys

CASES = {"closed wall": "wall_face.toml", "open face": "open_face.toml"}
#: the paper's bound on the density fluctuations
PAPER_BOUND = 0.05


def _profile(out: Path, point: str) -> dict[str, np.ndarray] | None:
    from ..extras import available
    from ..io.outputs import PROFILES_NAME, read_profiles

    path = out / "points" / point / PROFILES_NAME
    if not (available("h5py") and path.exists()):
        return None
    return read_profiles(path)[0]


def face_crossings(out: Path, point: str, cfg: dict[str, Any]) -> dict:
    """Crossings of the face (the core's bottom, ``y = l_0 + l_bc``) by
    mobile particles inside the core's x range between consecutive frames
    of ``trajectory.gsd`` after the equilibration: ``up``, ``down``
    (counts), ``frames`` (frame pairs) and ``rate`` (crossings per unit face
    length and unit time, both ways, at this frame spacing). Empty without
    gsd or the file."""
    from ..extras import available
    from ..io.outputs import RESULTS_NAME, TRAJECTORY_NAME, read_json

    folder = out / "points" / point
    if not (available("gsd") and (folder / TRAJECTORY_NAME).exists()):
        return {}
    import gsd.hoomd

    g, m = cfg["geometry"], cfg["measurement"]
    L = g["l"] + 2 * g["l_bc"] + 2 * g["l_0"]
    y_f = g["l_0"] + g["l_bc"] - 0.5 * L  # box-centred coordinates
    x_lo, x_hi = y_f, y_f + g["l"]  # the core's x range (a square core)
    up = down = frames = 0
    prev = None
    with gsd.hoomd.open(str(folder / TRAJECTORY_NAME), "r") as traj:
        for fr in traj:
            if fr.configuration.step <= m["equilibration"]:
                continue
            pos = np.asarray(fr.particles.position, dtype=np.float64)
            if prev is not None:
                y0, y1 = prev[:, 1] - y_f, pos[:, 1] - y_f
                ok = (fr.particles.typeid != 1) & (np.abs(y1 - y0) < 0.5 * L)
                ok &= (prev[:, 0] >= x_lo) & (prev[:, 0] < x_hi)
                up += int(np.sum(ok & (y0 < 0) & (y1 >= 0)))
                down += int(np.sum(ok & (y0 >= 0) & (y1 < 0)))
                frames += 1
            prev = pos
    if frames == 0:
        return {}
    dt = float(read_json(folder / RESULTS_NAME)["dt"])
    span = frames * int(m["sample_every"]) * dt
    return {
        "up": up,
        "down": down,
        "frames": frames,
        "rate": (up + down) / (span * g["l"]),
    }


def face_numbers(prof: dict[str, np.ndarray], rho0: float, kT: float) -> dict:
    """Density and temperature next to the face (the first slab) against the
    bulk (the upper half of the slabs) and the target, their largest
    deviations across the slabs, and the normal velocity next to the face."""
    rho, t = prof["mass_density"], prof["kT"]
    bulk = float(np.mean(rho[len(rho) // 2 :]))
    return {
        "rho_face": float(rho[0] / bulk),
        "rho_bulk": bulk / rho0,
        "rho_dev": float(np.max(np.abs(rho / bulk - 1.0))),
        "kT_face": float(t[0] / kT),
        "kT_dev": float(np.max(np.abs(t / kT - 1.0))),
        "vy_face": float(prof["velocity"][0, 1]),
    }


ROWS = (
    ("rho_face", "density next to the face / core bulk", "1 (within 5 %)"),
    ("rho_dev", "largest |rho/rho_bulk - 1| over the core slabs", "<= 0.05"),
    ("rho_bulk", "core bulk density / rho0", "1"),
    ("kT_face", "kT next to the face / kT_0", "1 (temperature controlled)"),
    ("kT_dev", "largest |kT/kT_0 - 1| over the core slabs", "small"),
    ("vy_face", "normal velocity v_y next to the face", "~0 (v_bar = 0 on the face)"),
)


def _crossing_rows(case: str, cross: list[dict]) -> list[Row]:
    """The face crossings of a case's seeds (none without trajectories)."""
    cross = [c for c in cross if c]
    if not cross:
        return []
    rate = mean_sem([c["rate"] for c in cross])
    up, down = sum(c["up"] for c in cross), sum(c["down"] for c in cross)
    closed = case == "closed wall"
    paper = "none (no penetration)" if closed else "crossed by diffusion"
    if closed:
        note = "agrees" if up + down == 0 else f"{up + down} crossings"
    else:
        z = (up - down) / np.sqrt(up + down) if up + down else float("nan")
        note = f"{up} up, {down} down (balance z = {z:+.1f})"
    return [
        Row(
            f"{case}: particles crossing the face per length and time",
            paper,
            rate[0],
            rate[1],
            note,
        )
    ]


def run_fig10(quick: bool, out: Path, workers: int) -> ItemResult:
    """The closed wall and the open face, several seeds each."""
    seeds = (1,) if quick else (1, 2, 3)
    pts, consts = {}, {}
    for case, file in CASES.items():
        base = base_config(file)
        consts[case] = (float(base["fluid"]["rho0"]), float(base["fluid"]["kT"]))
        if quick:
            base = with_keys(
                base,
                {
                    "run.steps": 300,
                    "measurement.equilibration": 100,
                    "geometry.wall_equilibration": 50,
                },
            )
        if available("gsd"):  # a frame per sample: the face crossings
            every = base["measurement"]["sample_every"]
            base = with_keys(base, {"output.trajectory_every": every})
        for s in seeds:
            pts[f"{case.split()[1]}_s{s}"] = with_keys(base, {"run.seed": s})
    run_points(pts, out, workers)
    rows: list[Row] = []
    data: dict[str, Any] = {}
    rho_series, kt_series = [], []
    for case in CASES:
        names = [f"{case.split()[1]}_s{s}" for s in seeds]
        got = [_profile(out, n) for n in names]
        profs = [p for p in got if p is not None]
        if not profs:
            continue
        nums = [face_numbers(p, *consts[case]) for p in profs]
        data[case] = nums
        for key, label, paper in ROWS:
            m, e = mean_sem([n[key] for n in nums])
            note = ""
            if key == "rho_dev":
                note = "agrees" if m <= PAPER_BOUND else "above the paper's 5 %"
            rows.append(Row(f"{case}: {label}", paper, m, e, note))
        rows += _crossing_rows(case, [face_crossings(out, p, pts[p]) for p in names])
        y = profs[0]["bin_centres"].tolist()
        rho = np.mean([p["mass_density"] / consts[case][0] for p in profs], axis=0)
        kt = np.mean([p["kT"] / consts[case][1] for p in profs], axis=0)
        style = "o-" if case == "closed wall" else "s--"
        rho_series.append({"label": case, "x": y, "y": rho.tolist(), "style": style})
        kt_series.append({"label": case, "x": y, "y": kt.tolist(), "style": style})
    panels: list[dict[str, Any]] = [
        {
            "title": "density across the face (paper Fig. 10b-c)",
            "xlabel": "y",
            "ylabel": "rho / rho0",
            "series": rho_series,
            "hlines": [[1.0, "rho0"]],
        },
        {
            "title": "temperature across the face",
            "xlabel": "y",
            "ylabel": "kT / kT_0",
            "series": kt_series,
            "hlines": [[1.0, "target"]],
        },
    ]
    return ItemResult(rows, panels, data)


ITEM = Item(
    "fig10", "Fig. 10", "a closed wall and an open face", "wall_face.toml", run_fig10
)

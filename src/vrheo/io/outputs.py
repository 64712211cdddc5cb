"""The run folder: provenance, results, time series, profiles, trajectory.

Layout of ``RUN_DIR``::

    config.resolved.toml   every key of the experiment with its value
    manifest.json          seed, package/numba/numpy versions, git hash,
                           thread count, command line, start time, status
    results.json           every reported quantity: value, standard error, unit
    time_series.csv        one row per sample (step, time, kT, ...)
    profiles.h5            slab profiles with per-slab standard errors (16
                           blocks of the production samples), netCDF-4
                           dimensions, coordinates and units:
                           ``xarray.open_dataset(path, engine="h5netcdf")``
    trajectory.gsd         frames (GSD, HOOMD schema; OVITO opens it, and
                           colours by ``log/particles/region``)
    checkpoints/           exact-restart checkpoints (vrheo.io.checkpoint)
    report.html            self-contained report (vrheo.analysis.report)

Small text files are written atomically (temp file + fsync + os.replace), so
a killed run never leaves a torn results.json or CSV.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .checkpoint import _default_mode, atomic_write_text

CONFIG_NAME = "config.resolved.toml"
MANIFEST_NAME = "manifest.json"
RESULTS_NAME = "results.json"
SERIES_NAME = "time_series.csv"
PROFILES_NAME = "profiles.h5"
TRAJECTORY_NAME = "trajectory.gsd"
REPORT_NAME = "report.html"


def git_hash(path: str | Path | None = None) -> str | None:
    """The git commit of the vrheo source tree (with ``-dirty``), or None."""
    here = Path(path) if path is not None else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "describe", "--always", "--dirty", "--abbrev=40"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


#: the packages whose versions a run's manifest records
RECORDED_PACKAGES = ("numpy", "numba", "scipy", "pymbar", "pydantic", "gsd", "h5py",
                     "dask", "pandas", "matplotlib")  # fmt: skip


def dependency_versions() -> dict[str, str | None]:
    """Installed versions of :data:`RECORDED_PACKAGES` (None: not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def provenance(seed: int, threads: int) -> dict[str, Any]:
    """Versions, git hash, thread count, host and command line of this process."""
    import numba

    from .. import __version__

    return {
        "vrheo_version": __version__,
        "git_hash": git_hash(),
        "seed": int(seed),
        "threads": int(threads),
        "numba_version": numba.__version__,
        "numpy_version": np.__version__,
        # every dependency whose version can change a number or a file
        "dependency_versions": dependency_versions(),
        "python_version": platform.python_version(),
        "platform": platform.platform(),
        "command": sys.argv,
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def write_json(path: str | Path, data: Any) -> None:
    """Atomic JSON write (NaN written as null)."""
    atomic_write_text(path, json.dumps(_jsonable(data), indent=2) + "\n")


def read_json(path: str | Path) -> Any:
    """Read a JSON file."""
    return json.loads(Path(path).read_text())


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if np.isfinite(v) else None
    return x


def write_time_series(path: str | Path, columns: dict[str, np.ndarray]) -> None:
    """Atomic CSV: a header of the column names, one row per sample (repr floats)."""
    names = list(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    cols = [np.asarray(columns[k]) for k in names]
    for r in range(n):
        w.writerow([repr(c[r].item()) for c in cols])
    atomic_write_text(path, buf.getvalue())


def read_time_series(path: str | Path) -> dict[str, np.ndarray]:
    """Read a time-series CSV back into float columns."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    names, body = rows[0], rows[1:]
    data = np.array(body, dtype=np.float64).reshape(len(body), len(names))
    return {k: data[:, i] for i, k in enumerate(names)}


#: the slab profiles' variables: their dimensions (``AXIS`` is the profile
#: axis' name, x, y or z) and units (``D``: the dimension)
PROFILE_DIMS: dict[str, tuple[str, ...]] = {
    "bin_centres": ("AXIS",),
    "bin_edges": ("edge",),
    "number_density": ("AXIS",),
    "mass_density": ("AXIS",),
    "velocity": ("AXIS", "component"),
    "kT": ("AXIS",),
    "stress": ("AXIS", "part", "component", "component_j"),
    "stress_total": ("AXIS", "component", "component_j"),
    "target_velocity": ("AXIS", "component"),
    "trouton_input": ("AXIS",),
}
PROFILE_UNITS = {
    "bin_centres": "length",
    "bin_edges": "length",
    "number_density": "1/length^D",
    "mass_density": "mass/length^D",
    "velocity": "length/time",
    "kT": "energy",
    "stress": "STRESS",
    "stress_total": "STRESS",
    "target_velocity": "length/time",
    "trouton_input": "1",
}


def profile_layout(
    axis: str, dim: int, parts: list[str]
) -> tuple[dict[str, tuple[str, ...]], dict[str, str], dict[str, tuple]]:
    """``(dims, units, coords)`` of profiles.h5 for ``write_profiles``: every
    variable and its ``_error`` get named dimensions and units; the
    coordinates are the profile axis (the slab centres), ``edge``,
    ``component`` and ``component_j`` (0, 1, 2 = x, y, z) and ``part``."""
    stress = "force/length" if dim == 2 else "force/length^2"
    dims, units = {}, {}
    for name, d in PROFILE_DIMS.items():
        d = tuple(axis if x == "AXIS" else x for x in d)
        u = PROFILE_UNITS[name].replace("^D", f"^{dim}").replace("STRESS", stress)
        for n in (name, f"{name}_error"):
            dims[n], units[n] = d, u
    coords = {
        "component": (np.arange(3), "1", "x, y, z"),
        "component_j": (np.arange(3), "1", "x, y, z"),
        "part": (np.arange(len(parts)), "1", ", ".join(parts)),
    }
    return dims, units, coords


def write_profiles(
    path: str | Path,
    profiles: dict[str, np.ndarray],
    attrs: dict[str, Any],
    dims: dict[str, tuple[str, ...]] | None = None,
    units: dict[str, str] | None = None,
    coords: dict[str, tuple] | None = None,
) -> None:
    """HDF5 file of binned profiles (h5py), written to a temp name then renamed.

    ``profiles`` maps dataset names (may contain ``/`` for groups) to arrays;
    ``attrs`` go to the root (bin axis, sample counts). With ``dims`` (name
    -> dimension names), the datasets get netCDF-4 dimension scales, so that
    ``xarray.open_dataset(path, engine="h5netcdf")`` reads named dimensions
    and coordinates; ``units`` become each dataset's ``units`` attribute;
    ``coords`` adds coordinate datasets ``name -> (values, units, labels)``.
    A dimension without a coordinate gets the dataset of that name when it
    exists (the profile axis: the slab centres).
    """
    import h5py

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with h5py.File(tmp, "w") as f:
        for k, v in attrs.items():
            f.attrs[k] = v if not isinstance(v, dict) else json.dumps(v)
        scales = _coordinate_scales(f, profiles, dims or {}, coords or {})
        for name, arr in profiles.items():
            if name in f:  # written as a coordinate already
                continue
            ds = f.create_dataset(name, data=np.asarray(arr))
            if units and name in units:
                ds.attrs["units"] = units[name]
            for i, dim_name in enumerate((dims or {}).get(name, ())):
                if dim_name in scales and i < ds.ndim:
                    ds.dims[i].attach_scale(scales[dim_name])
        f.flush()
    _default_mode(tmp)
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _coordinate_scales(f, profiles, dims, coords) -> dict[str, Any]:
    """Create the dimension-scale datasets; ``{dimension name: dataset}``."""
    scales: dict[str, Any] = {}
    needed = {d for name in profiles for d in dims.get(name, ())}
    for d in sorted(needed):
        if d in coords:
            values, unit, labels = coords[d]
            ds = f.create_dataset(d, data=np.asarray(values))
            ds.attrs["units"] = unit
            ds.attrs["labels"] = labels
        else:
            source = next((n for n, dd in dims.items() if dd == (d,) and n in
                           profiles and n.startswith("bin_")), None)  # fmt: skip
            if source is None:
                continue
            ds = f.create_dataset(d, data=np.asarray(profiles[source]))
            ds.attrs["units"] = "length"
        ds.make_scale(d)
        scales[d] = ds
    return scales


def read_profiles(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a profiles HDF5 file: (datasets by path, root attributes)."""
    import h5py

    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        attrs = {
            k: (v.item() if getattr(v, "size", 0) == 1 else v)
            for k, v in f.attrs.items()
        }

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]

        f.visititems(visit)
    return out, attrs


#: ``log/particles/region`` codes of the GSD trajectory (the shell is the
#: boundary-condition region Omega_bc; a periodic box is all "core")
REGION_CODES = {"core": 0, "shell": 1, "buffer": 2, "wall": 3}


class TrajectoryWriter:
    """GSD trajectory frames (HOOMD schema, read by OVITO and gsd.hoomd).

    Positions are written in tag order, shifted to the box-centred convention
    of HOOMD (``[-L/2, L/2)``); in 2D ``configuration.dimensions = 2`` and
    ``L_z = 1``. Particle types: ``fluid`` and ``wall`` (frozen); with
    ``bonds`` (an (M, 2) table of tags, e.g. ``FENEBonds.bonds``) also
    ``chain`` (mobile particles of typeid 1) and the bonds (type ``fene``), so
    that OVITO draws the chains.

    With ``regions`` (a function of the state giving each particle's region
    code, in the state's order) every frame carries ``log/particles/region``
    (int8, :data:`REGION_CODES`: 0 core, 1 shell, 2 buffer, 3 wall), which
    OVITO reads as a particle property to colour by.

    On resume, :meth:`truncate` drops frames written after the checkpoint, so
    the trajectory equals the uninterrupted one.
    """

    def __init__(
        self,
        path: str | Path,
        dim: int,
        box_lengths: np.ndarray,
        bonds: np.ndarray | None = None,
        regions: Callable[[Any], np.ndarray] | None = None,
    ) -> None:
        self.path = Path(path)
        self.regions = regions
        self.bonds = None if bonds is None else np.asarray(bonds, dtype=np.uint32)
        self.dim = dim
        self.L3 = np.ones(3)
        self.L3[:dim] = np.asarray(box_lengths)[:dim]

    def truncate(self, last_step: int) -> None:
        """Keep only frames with step <= last_step (rewrites the file)."""
        import gsd.hoomd

        if not self.path.exists():
            return
        try:
            with gsd.hoomd.open(str(self.path), "r") as old:
                frames = [fr for fr in old if fr.configuration.step <= last_step]
        except Exception:  # a frame torn by the kill: start the file afresh
            frames = []
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        with gsd.hoomd.open(str(tmp), "w") as new:
            for fr in frames:
                new.append(fr)
        os.replace(tmp, self.path)

    def append(self, state) -> None:
        """Append the current frame of a ``vrheo.State``."""
        import gsd.hoomd

        fr = gsd.hoomd.Frame()
        fr.configuration.step = int(state.step)
        fr.configuration.dimensions = self.dim
        fr.configuration.box = [*self.L3.tolist(), 0.0, 0.0, 0.0]
        n = state.n
        pos = state.by_tag("pos") - 0.5 * self.L3
        if self.dim == 2:
            pos[:, 2] = 0.0
        fr.particles.N = n
        fr.particles.position = pos.astype(np.float32)
        fr.particles.velocity = state.by_tag("vel").astype(np.float32)
        fr.particles.mass = state.by_tag("mass").astype(np.float32)
        fr.particles.types = ["fluid", "wall"]
        typeid = state.by_tag("frozen").astype(np.uint32)
        if self.bonds is not None:
            fr.particles.types = ["fluid", "wall", "chain"]
            typeid[(typeid == 0) & (state.by_tag("typeid") == 1)] = 2
            # positions are in tag order: the bond table indexes them directly
            fr.bonds.N = self.bonds.shape[0]
            fr.bonds.types = ["fene"]
            fr.bonds.typeid = np.zeros(self.bonds.shape[0], dtype=np.uint32)
            fr.bonds.group = self.bonds
        fr.particles.typeid = typeid
        if self.regions is not None:
            code = np.asarray(self.regions(state), dtype=np.int8).copy()
            code[state.frozen != 0] = REGION_CODES["wall"]
            in_tag_order = np.empty_like(code)
            in_tag_order[state.tag] = code
            fr.log["particles/region"] = in_tag_order
        mode = "r+" if self.path.exists() else "w"
        with gsd.hoomd.open(str(self.path), mode) as f:
            f.append(fr)


class UnitConverter:
    """Reduced -> physical units for reported quantities (pint).

    Args:
        units: the ``[units]`` table: ``length``, ``mass`` and ``energy`` or
            ``time`` (strings pint reads, e.g. ``"1 um"``).
        dim: 2 or 3 (``length^D`` in densities and stresses).

    A reported unit string is an expression of ``energy``, ``mass``,
    ``length``, ``time``, ``force`` (= energy/length) and ``length^D``, e.g.
    ``"force/length"`` or ``"mass/(length time)"``; ``"1"`` is dimensionless.
    """

    #: preferred physical units, first match of dimensionality wins
    PREFERRED = (
        "Pa*s",
        "Pa*s*m",
        "Pa",
        "N/m",
        "1/s",
        "kg/m**3",
        "kg/m**2",
        "J",
        "m/s",
        "m",
        "s",
        "kg",
    )

    def __init__(self, units: dict[str, str], dim: int) -> None:
        import pint

        self.ureg: Any = pint.UnitRegistry()
        u: Any = self.ureg
        self.dim = dim
        L = u.Quantity(units["length"])
        M = u.Quantity(units["mass"])
        if units.get("energy") is not None:
            E = u.Quantity(units["energy"])
            T = (L * (M / E) ** 0.5).to_base_units()
        else:
            T = u.Quantity(units["time"])
            E = (M * L**2 / T**2).to_base_units()
        self.scales = {"length": L, "mass": M, "time": T, "energy": E, "force": E / L}

    def scale(self, unit: str):
        """The pint Quantity of one reduced ``unit``."""
        expr = unit.replace("length^D", f"length**{self.dim}").replace("^", "**")
        expr = expr.replace("(length time)", "(length*time)")
        if expr.strip() in ("1", ""):
            return self.ureg.Quantity(1.0)
        return eval(expr, {"__builtins__": {}}, dict(self.scales))

    def convert(self, value: float, error: float, unit: str) -> dict[str, Any] | None:
        """``{"value", "error", "unit"}`` in physical units, or None if unknown."""
        try:
            q = self.scale(unit)
        except Exception:
            return None
        if not hasattr(q, "to_base_units"):
            return None
        q = q.to_base_units()
        if q.dimensionless:
            return {"value": value, "error": error, "unit": ""}
        for target in self.PREFERRED:
            t = self.ureg.Unit(target)
            if q.dimensionality == t.dimensionality:
                f = q.to(t).magnitude
                return {"value": value * f, "error": error * f, "unit": target}
        f = q.magnitude
        return {"value": value * f, "error": error * f, "unit": f"{q.units:~}"}

    def convert_results(self, results: dict[str, Any]) -> None:
        """Add a ``physical`` entry to every result (in place)."""
        for v in results.values():
            if isinstance(v, dict) and "unit" in v and "value" in v:
                phys = self.convert(v["value"], v.get("error", float("nan")), v["unit"])
                if phys is not None:
                    v["physical"] = phys

"""Sweeps: many experiments in parallel on Dask, and the flow curves
(replica means against the first numeric axis, one series per combination
of the other axes) assembled from their results."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..io.config import override_steps
from .rundir import locked, resume_run, start_run


def run_sweep_member(config: dict[str, Any], run_dir: str) -> dict[str, Any]:
    """Run (or resume, or skip when finished) one sweep member; Dask task.

    Returns ``{"member", "status", "results", "main_quantity", "error"}``.
    """
    from pathlib import Path

    from ..io.checkpoint import latest_checkpoint
    from ..io.config import validate_experiment
    from ..io.outputs import MANIFEST_NAME, RESULTS_NAME, read_json

    folder = Path(run_dir)
    name = folder.name
    try:
        man = (
            read_json(folder / MANIFEST_NAME)
            if (folder / MANIFEST_NAME).exists()
            else {}
        )
        if man.get("status") == "finished" and (folder / RESULTS_NAME).exists():
            payload = read_json(folder / RESULTS_NAME)
            status = "finished"
        elif latest_checkpoint(folder) is not None:
            payload = resume_run(folder)
            status = "finished"
        else:
            if folder.exists() and not (folder / MANIFEST_NAME).exists():
                import shutil

                shutil.rmtree(folder)  # killed before its manifest: start afresh
            cfg = validate_experiment(config)
            payload = start_run(cfg, folder, overwrite=True)
            status = "finished"
    except Exception as exc:  # a failed member must not sink the sweep
        return {
            "member": name,
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": _keep_traceback(folder),
            "results": {},
            "main_quantity": None,
        }
    return {
        "member": name,
        "status": status,
        "results": payload.get("results", {}),
        "main_quantity": payload.get("main_quantity"),
        "error": None,
    }


#: the flat sweep table (one row per member)
TABLE_NAME = "sweep_table"


def flat_table(table: list[dict[str, Any]]):
    """The sweep as a pandas DataFrame: one row per member (``member``,
    ``replica``, ``status``, ``error``, one column per swept key), one column
    per result (its value) and ``<result>_error`` (its standard error)."""
    from ..extras import require

    pd = require("pandas", "the sweep table")

    rows = []
    for r in table:
        row: dict[str, Any] = {
            "member": r["member"],
            "replica": r.get("replica"),
            "status": r.get("status"),
            "error": r.get("error"),
        }
        row.update(r.get("overrides", {}))
        for name, v in r.get("results", {}).items():
            if isinstance(v, dict) and "value" in v:
                row[name] = v["value"]
                row[f"{name}_error"] = v.get("error")
        rows.append(row)
    return pd.DataFrame(rows)


def write_flat_table(table: list[dict[str, Any]], out_dir) -> list[str]:
    """Write ``sweep_table.csv`` (and ``sweep_table.parquet`` when pyarrow is
    installed: ``pip install vrheo[parquet]``); the paths written."""
    from ..io.checkpoint import atomic_write_text

    df = flat_table(table)
    csv = out_dir / f"{TABLE_NAME}.csv"
    atomic_write_text(csv, df.to_csv(index=False))
    out = [str(csv)]
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return out
    pq = out_dir / f"{TABLE_NAME}.parquet"
    df.to_parquet(pq, index=False)
    out.append(str(pq))
    return out


#: where a failed member keeps its traceback
TRACEBACK_NAME = "traceback.txt"


def _keep_traceback(folder) -> str | None:
    """Write the traceback being handled to ``folder/traceback.txt``; its path
    (None when the folder cannot be written)."""
    import traceback

    from ..io.checkpoint import atomic_write_text

    try:
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder / TRACEBACK_NAME, traceback.format_exc())
    except OSError:
        return None
    return str(folder / TRACEBACK_NAME)


def _curve_points(
    rows: list[tuple[float, float, float]],
) -> tuple[list[float], list[float], list[float], list[int]]:
    """Replica means and errors of ``(x, value, error)`` rows, sorted by x."""
    groups: dict[float, list[tuple[float, float]]] = {}
    for x, v, e in rows:
        groups.setdefault(x, []).append((v, e))
    xs = sorted(groups)
    vals, errs, nrep = [], [], []
    for x in xs:
        arr = np.array(groups[x], dtype=np.float64)
        n = len(arr)
        vals.append(float(arr[:, 0].mean()))
        # independent replicas: error of the mean of n estimates
        e_in = float(np.sqrt(np.nansum(arr[:, 1] ** 2)) / n)
        e_out = float(arr[:, 0].std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0
        errs.append(max(e_in, e_out))
        nrep.append(n)
    return xs, vals, errs, nrep


def _flow_curve(spec: dict[str, Any], table: list[dict[str, Any]], qty: str | None):
    """Replica-averaged main quantity against the first numeric sweep axis.

    With one varying axis: ``x``, ``value``, ``error``, ``replicas``. When
    another axis takes several values at one x (a grid of rates x chain
    lengths, say; not a zip partner, which x fixes), members are never
    averaged across it: the curve holds one ``series`` entry per combination
    of those axes (``label``, ``fixed`` = their values, and its own ``x``,
    ``value``, ``error``, ``replicas``), and no top-level points.
    """
    axes = list(spec["axes"])
    if not axes or qty is None:
        return None
    x_name = next(
        (a for a in axes if all(isinstance(v, int | float) for v in spec["axes"][a])),
        None,
    )
    if x_name is None:
        return None
    done = [r for r in table if r.get("status") == "finished"]

    def splits(a: str) -> bool:
        # a series axis takes several values at one x (grid; not a zip
        # partner of x, whose value x itself fixes)
        seen: dict[float, set[str]] = {}
        for r in done:
            x = float(r["overrides"][x_name])
            seen.setdefault(x, set()).add(str(r["overrides"][a]))
        return any(len(v) > 1 for v in seen.values())

    others = [a for a in axes if a != x_name and splits(a)]
    by_series: dict[tuple, list[tuple[float, float, float]]] = {}
    for row in table:
        v = row.get("results", {}).get(qty)
        if row.get("status") != "finished" or not v:
            continue
        key = tuple(row["overrides"][a] for a in others)
        x = float(row["overrides"][x_name])
        by_series.setdefault(key, []).append((x, v["value"], v["error"]))
    curve: dict[str, Any] = {
        "x_name": x_name,
        "quantity": qty,
        "reference": 1.0 if qty.endswith("_over_eta") else None,
    }
    if not others:
        xs, vals, errs, nrep = _curve_points(by_series.get((), []))
        curve.update(x=xs, value=vals, error=errs, replicas=nrep)
        return curve

    def order(key: tuple) -> list[tuple[int, float, str]]:
        # numeric values in numeric order (N = 2 before N = 16)
        return [
            (0, float(v), "") if isinstance(v, int | float) else (1, 0.0, str(v))
            for v in key
        ]

    series = []
    for key in sorted(by_series, key=order):
        xs, vals, errs, nrep = _curve_points(by_series[key])
        fixed = dict(zip(others, key, strict=True))
        label = ", ".join(f"{a.rsplit('.', 1)[-1]} = {v}" for a, v in fixed.items())
        series.append(
            {
                "label": label,
                "fixed": fixed,
                "x": xs,
                "value": vals,
                "error": errs,
                "replicas": nrep,
            }
        )
    curve["series"] = series
    return curve


#: results assembled against the sweep axis besides the main quantity
CURVE_QUANTITIES = (
    "eta_s",
    "N1",
    "N2",
    "Psi1",
    "eta_E",
    "eta_U",
    "eta_bonded",
    "eta_minus_eta_input",
    "N1_bonded",
    "eta_E_bonded",
    "eta_E_minus_4eta_input",
    "eta_U_bonded",
    "eta_U_minus_3eta_input",
    "chain_theta_deg",
    "chain_R2",
    "chain_R2_over_R2_0",
    "chain_Rg2",
)


def _curves(spec: dict[str, Any], table: list[dict[str, Any]], qty: str | None):
    """``{name: curve}`` of the main quantity and of every ``CURVE_QUANTITIES``
    entry that the finished members report (error bars as ``_flow_curve``)."""
    names = [qty] if qty else []
    names += [q for q in CURVE_QUANTITIES if q != qty]
    out: dict[str, Any] = {}
    for q in names:
        if not any(q in r.get("results", {}) for r in table):
            continue
        c = _flow_curve(spec, table, q)
        if c is not None and (c.get("x") or c.get("series")):
            out[q] = c
    return out


def run_sweep(
    spec: dict[str, Any],
    members: list,
    out_dir,
    scheduler: str | None = None,
    n_workers: int | None = None,
    steps: int | None = None,
    log: Callable[[str], None] | None = None,
    batch: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run sweep members in parallel on Dask; write ``sweep_results.json``.

    Args:
        spec: the sweep spec of ``load_sweep`` (mode, replicas, axes).
        members: the ``SweepMember`` list of ``load_sweep``.
        out_dir: sweep folder; member ``k`` runs in ``out_dir/members/<name>``.
        scheduler: address of an existing Dask scheduler (``tcp://host:8786``);
            default a ``LocalCluster`` of ``n_workers`` single-threaded worker
            processes (default: the machine's cores).
        steps: override ``run.steps`` of every member (trial runs).
        batch: run the members as batch jobs instead, ``{"system": "slurm"
            | "pbs" | "local", "jobs": n, "options": {...}}`` (dask-jobqueue,
            :func:`batch_cluster`).

    Members whose folder holds a finished run are not rerun; interrupted ones
    resume from their last checkpoint. With ``scheduler``, ``out_dir`` must be
    on a file system that the workers share (same path). Each member runs
    with ``run.threads`` (default 1: the parallelism is across members).
    """
    from pathlib import Path

    from ..extras import require

    require("distributed", "vrheo sweep (Dask)")  # before anything is written
    require("pandas", "the sweep table")
    log = log or (lambda s: None)
    out_dir = Path(out_dir)
    with locked(out_dir):  # a second sweep on this folder is refused
        return _sweep(spec, members, out_dir, scheduler, n_workers, steps, log, batch)


def _sweep(
    spec, members, out_dir, scheduler, n_workers, steps, log, batch
) -> dict[str, Any]:
    """:func:`run_sweep` once the sweep folder is locked."""
    from ..io.outputs import write_json

    (out_dir / "members").mkdir(parents=True, exist_ok=True)
    tasks = _member_tasks(members, out_dir, steps)
    rows = _run_on_dask(tasks, scheduler, n_workers, log, batch)
    table = [rows[m.name] for m in members if m.name in rows]
    qty = next((r["main_quantity"] for r in table if r.get("main_quantity")), None)
    summary = {
        "mode": spec["mode"],
        "replicas": spec["replicas"],
        "axes": spec["axes"],
        "main_quantity": qty,
        "table": table,
        "flow_curve": _flow_curve(spec, table, qty),
        # N1, Psi1, chain orientation and stretch, ... against the same axis
        "curves": _curves(spec, table, qty),
    }
    write_json(out_dir / "sweep_results.json", summary)
    write_flat_table(table, out_dir)
    from ..extras import available

    if available("matplotlib"):
        from ..analysis.report import write_report

        write_report(out_dir)
    else:
        log("report.html not written: matplotlib is not installed")
    return summary


def _member_tasks(members: list, out_dir, steps: int | None) -> list[tuple]:
    """``(member, config dict, folder)`` per member: one thread each unless
    ``run.threads`` says otherwise, ``steps`` applied (trial runs)."""
    tasks = []
    for m in members:
        d = m.config.model_dump()
        if d["run"]["threads"] is None:
            d["run"]["threads"] = 1
        if steps is not None:
            override_steps(d, steps)
        tasks.append((m, d, str(out_dir / "members" / m.name)))
    return tasks


#: batch systems of ``vrheo sweep --batch`` (dask-jobqueue classes); "local"
#: is a stand-in with the same code path on this machine
BATCH_SYSTEMS = ("slurm", "pbs", "local")
#: defaults of every batch job: one single-threaded worker
BATCH_DEFAULTS: dict[str, Any] = {
    "cores": 1,
    "processes": 1,
    "memory": "2GB",
    "walltime": "01:00:00",
    "job_script_prologue": ["export NUMBA_NUM_THREADS=1"],
}


#: environment of every local Dask worker: runs default to one Numba thread
#: (``build.set_threads``), so that n workers use n cores. vrheo's own
#: variable, given to the workers only: NUMBA_NUM_THREADS cannot be used,
#: since a worker imports Numba before the Nanny sets its environment, and
#: Numba refuses a changed NUMBA_NUM_THREADS once its threads run.
WORKER_ENV = {"VRHEO_THREADS": "1"}


def local_cluster(n_workers: int) -> Any:
    """A local Dask cluster of ``n_workers`` single-threaded worker
    processes (each with :data:`WORKER_ENV`)."""
    from dask.distributed import LocalCluster

    return LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        env=dict(WORKER_ENV),
    )


def batch_cluster(system: str, options: dict[str, Any] | None = None) -> Any:
    """A dask-jobqueue cluster (``SLURMCluster``, ``PBSCluster``) with
    :data:`BATCH_DEFAULTS` updated by ``options``; not yet scaled.
    ``"local"``: a ``LocalCluster`` (no jobs submitted), for tests.

    Raises ``ConfigError`` naming ``--batch`` or ``--batch-option``."""
    from ..errors import ConfigError

    if system not in BATCH_SYSTEMS:
        raise ConfigError("--batch", system, " or ".join(BATCH_SYSTEMS))
    if system == "local":
        return local_cluster(0)
    try:
        import dask_jobqueue
    except ImportError:
        raise ConfigError(
            "--batch", system, "dask-jobqueue installed (pip install vrheo[cluster])"
        ) from None
    cls = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}
    kw = {**BATCH_DEFAULTS, **(options or {})}
    try:
        return cls[system](**kw)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            "--batch-option", options, f"{system} options ({exc})"
        ) from None


def _run_on_dask(
    tasks: list[tuple],
    scheduler: str | None,
    n_workers: int | None,
    log: Callable[[str], None],
    batch: dict[str, Any] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run the members on a local cluster (or ``scheduler``, or batch jobs);
    their rows by member name, as they finish."""
    import os

    from dask.distributed import Client, as_completed

    cluster = None
    if batch is not None:
        cluster = batch_cluster(batch["system"], batch.get("options"))
        jobs = max(1, min(int(batch.get("jobs") or len(tasks)), len(tasks)))
        cluster.scale(jobs)
        client = Client(cluster)
        log(f"{batch['system']} cluster: {jobs} job(s) of one worker")
    elif scheduler is None:
        n = n_workers or os.cpu_count() or 1
        n = max(1, min(n, len(tasks)))
        cluster = local_cluster(n)
        client = Client(cluster)
        log(f"local Dask cluster: {n} worker(s)")
    else:
        client = Client(scheduler)
        log(f"Dask scheduler {scheduler}")
    rows: dict[str, dict[str, Any]] = {}
    try:
        futures = {
            client.submit(
                run_sweep_member,
                d,
                path,
                key=f"vrheo-{m.name}-{os.getpid()}",
                pure=False,
            ): m
            for m, d, path in tasks
        }
        for done, fut in enumerate(as_completed(futures), start=1):
            m = futures[fut]
            r = fut.result()
            r["overrides"] = m.overrides
            r["replica"] = m.replica
            rows[m.name] = r
            log(
                f"[{done}/{len(futures)}] member {m.name}: {r['status']}"
                + (f" ({r['error']})" if r.get("error") else "")
                + (f"; traceback in {r['traceback']}" if r.get("traceback") else "")
            )
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return rows

"""Many micro cells on Dask, each restartable from its last checkpoint.

A :class:`CellPool` keeps its cells as checkpoint files in a folder that every
worker can read (a local disk for a ``LocalCluster``, a shared file system
on a cluster)::

    FOLDER/pool.json                    names of the cells
    FOLDER/cells/NAME/call_000000K.npz  the cell after K calls (the last two)
    FOLDER/cells/NAME/response_K.json   the response of call K (all kept)

A call of a cell is one Dask task. It takes the cell after ``K`` calls from
its worker's memory (the usual case) or else from ``call_K.npz``, advances
it, writes ``call_{K+1}.npz`` and ``response_{K+1}.json`` atomically and
returns the
:class:`~vrheo.coupling.cell.CellResponse`. The calls of one cell are
chained (each task depends on the previous one) and the calls of different
cells run in parallel. Because a task only reads version ``K`` and writes
version ``K + 1`` (a finished call is answered from its response file),
running it twice gives the same files bitwise: when a
worker is lost, Dask reruns its tasks elsewhere, they restart from the last
checkpoint, and the cells end bitwise where they would have; a pool killed
outright reopens with :meth:`CellPool.open` at each cell's last complete
call.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..io.checkpoint import atomic_write_text
from .cell import CellResponse, MicroCell

POOL_FILE = "pool.json"
_CALL = re.compile(r"^call_(\d{9})\.npz$")

#: cells held by this worker process: (folder, name) -> (calls, MicroCell)
_WORKER_CELLS: dict[tuple[str, str], tuple[int, MicroCell]] = {}


def call_path(folder: str | Path, name: str, calls: int) -> Path:
    """``FOLDER/cells/NAME/call_<calls>.npz``."""
    return Path(folder) / "cells" / name / f"call_{int(calls):09d}.npz"


def response_path(folder: str | Path, name: str, calls: int) -> Path:
    """``FOLDER/cells/NAME/response_<calls>.json``: the response of call
    number ``calls`` (kept, so that a call whose result was lost with a
    worker is answered again without being rerun)."""
    return Path(folder) / "cells" / name / f"response_{int(calls):09d}.json"


def saved_calls(folder: str | Path, name: str) -> list[int]:
    """The call counts of the complete checkpoints of cell ``name``, sorted."""
    d = Path(folder) / "cells" / name
    if not d.is_dir():
        return []
    found = (_CALL.match(p.name) for p in d.iterdir())
    return sorted(int(m.group(1)) for m in found if m)


def advance_cell(
    folder: str,
    name: str,
    calls: int,
    L: np.ndarray,
    duration: float,
    ramp: bool,
    discard: float,
    after: object = None,
) -> CellResponse:
    """The Dask task of one call: cell ``name`` after ``calls`` calls,
    advanced by ``(L, duration)`` and saved as call ``calls + 1``. ``after``
    is the previous call's result (it only orders the tasks)."""
    done = response_path(folder, name, calls + 1)
    if done.exists():  # a rerun of a finished call (its result was lost)
        return CellResponse.from_dict(json.loads(done.read_text()))
    key = (str(Path(folder).resolve()), name)
    held = _WORKER_CELLS.get(key)
    if held is not None and held[0] == calls:
        cell = held[1]
    else:
        cell = MicroCell.load(call_path(folder, name, calls))
    _WORKER_CELLS.pop(key, None)  # a failure below leaves no stale cell
    resp = cell.advance(L, duration, ramp=ramp, discard=discard)
    cell.save(call_path(folder, name, calls + 1))
    atomic_write_text(done, json.dumps(resp.as_dict()))
    _WORKER_CELLS[key] = (calls + 1, cell)
    for old in saved_calls(folder, name):
        if old < calls:
            Path(call_path(folder, name, old)).unlink(missing_ok=True)
    return resp


class CellPool:
    """Micro cells advanced in parallel on Dask, returning futures.

    Args:
        folder: where the cells' checkpoints live (readable by every worker).
        client: a ``dask.distributed.Client``; else ``scheduler`` (an address)
            or a ``LocalCluster`` of ``n_workers`` single-threaded processes
            (default: the CPU count) is started and closed with the pool.
        scheduler: address of a running Dask scheduler.
        n_workers: workers of the local cluster.

    Give cells ``run.threads = 1`` when the workers fill the machine.

    >>> pool = CellPool("cells", n_workers=2)                    # doctest: +SKIP
    >>> pool.add("y0", cell)                                     # doctest: +SKIP
    >>> pool.advance("y0", L, 1.0).result().shear_stress()       # doctest: +SKIP
    """

    def __init__(
        self,
        folder: str | Path,
        client: Any = None,
        scheduler: str | None = None,
        n_workers: int | None = None,
    ) -> None:
        from ..extras import require

        require("distributed", "coupling.CellPool (Dask)")
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._cluster = None
        self._own_client = client is None
        if client is None:
            client, self._cluster = _start_client(scheduler, n_workers)
        self.client = client
        self.calls: dict[str, int] = {}
        self._last: dict[str, Any] = {}
        meta = self.folder / POOL_FILE
        if meta.exists():
            for name in json.loads(meta.read_text())["cells"]:
                done = saved_calls(self.folder, name)
                if done:
                    self.calls[name] = done[-1]

    @classmethod
    def open(cls, folder: str | Path, **kw: Any) -> CellPool:
        """Reopen a pool folder: every cell continues from its last complete
        call (a killed pool resumes bitwise)."""
        if not (Path(folder) / POOL_FILE).exists():
            raise ConfigError(
                "folder", str(folder), f"a cell pool folder ({POOL_FILE})"
            )
        return cls(folder, **kw)

    @property
    def names(self) -> list[str]:
        """The cells, in the order they were added."""
        return list(self.calls)

    def add(self, name: str, cell: MicroCell) -> None:
        """Add ``cell`` under ``name`` (its state now is call 0 of the pool)."""
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            raise ConfigError("name", name, "letters, digits, '_', '.', '-'")
        if name in self.calls:
            raise ConfigError("name", name, f"a new name (have {self.names})")
        cell.save(call_path(self.folder, name, 0))
        self.calls[name] = 0
        atomic_write_text(
            self.folder / POOL_FILE, json.dumps({"cells": self.names}, indent=1)
        )

    def add_warm(self, names: Iterable[str], template: MicroCell, seed: int) -> None:
        """Add one cell per name, each a :meth:`MicroCell.warm_copy` of
        ``template`` with seed ``seed + i``."""
        for i, name in enumerate(names):
            self.add(name, template.warm_copy(seed + i))

    def advance(
        self,
        name: str,
        L: object,
        duration: float,
        ramp: bool = False,
        discard: float = 0.0,
    ) -> Any:
        """Submit one call of cell ``name``; returns its Dask future (a
        :class:`CellResponse`). Calls of one cell run in submission order."""
        if name not in self.calls:
            raise ConfigError("name", name, f"one of the pool's cells {self.names}")
        n = self.calls[name]
        fut = self.client.submit(
            advance_cell,
            str(self.folder), name, n, np.asarray(L, dtype=np.float64),
            float(duration), bool(ramp), float(discard), self._last.get(name),
            key=f"vrheo-cell-{name}-{n + 1}-{os.getpid()}-{id(self)}",
            pure=False,
        )  # fmt: skip
        self.calls[name] = n + 1
        self._last[name] = fut
        return fut

    def advance_all(
        self,
        gradients: Sequence[object],
        duration: float,
        ramp: bool = False,
        discard: float = 0.0,
    ) -> list[CellResponse]:
        """One call of every cell (``gradients[i]`` for ``names[i]``), run in
        parallel; their responses in the same order."""
        if len(gradients) != len(self.calls):
            raise ConfigError(
                "gradients", len(gradients), f"one per cell ({len(self.calls)})"
            )
        futs = [
            self.advance(name, L, duration, ramp, discard)
            for name, L in zip(self.names, gradients, strict=True)
        ]
        return list(self.client.gather(futs))

    def load(self, name: str) -> MicroCell:
        """Cell ``name`` as of its last submitted call (waits for it)."""
        last = self._last.get(name)
        if last is not None:
            last.result()
        return MicroCell.load(call_path(self.folder, name, self.calls[name]))

    def close(self) -> None:
        """Close the client and the local cluster the pool started."""
        if self._own_client:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> CellPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _start_client(scheduler: str | None, n_workers: int | None) -> tuple[Any, Any]:
    """A client of ``scheduler``, or of a new local cluster (and the cluster)."""
    from dask.distributed import Client

    from ..experiment.sweep import local_cluster

    if scheduler is not None:
        return Client(scheduler), None
    cluster = local_cluster(n_workers or os.cpu_count() or 1)
    return Client(cluster), cluster

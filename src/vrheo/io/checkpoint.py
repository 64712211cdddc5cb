"""Exact-restart checkpoints, written atomically.

A checkpoint is one ``.npz`` (``np.savez``) holding the arrays of
``Simulation.state_dict()`` (particle arrays in their current order, forces of
the last step, neighbour-list reference positions, step, time, seed; the
counter-based random numbers carry no hidden state), the arrays of the
measurement recorders (prefixed ``meas/``) and the resolved config text
(``config_toml``, UTF-8 bytes). Restoring it continues the run bitwise
identically on the same thread count.

Atomic write (OpenMM ``safesave``): the file is written to a temporary name in
the same folder, flushed and fsync'ed, then renamed over the final name with
``os.replace`` (atomic on POSIX), and the folder is fsync'ed. A run killed at
any moment leaves either the previous checkpoint or the new one, never a torn
file. Only the ``keep`` most recent checkpoints are kept.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path

import numpy as np

CHECKPOINT_DIR = "checkpoints"
_NAME = re.compile(r"^checkpoint_(\d{12})\.npz$")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


def _default_mode(path: str | Path) -> None:
    """Give a temp file the mode a plain ``open`` would (mkstemp uses 0600)."""
    with contextlib.suppress(OSError):
        os.chmod(path, 0o666 & ~_UMASK)


def fsync_dir(path: str | Path) -> None:
    """fsync a folder so that a rename inside it is durable (POSIX)."""
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. platforms without dir fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file, fsync, os.replace)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        _default_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Atomic write of UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def checkpoint_path(run_dir: str | Path, step: int) -> Path:
    """``RUN_DIR/checkpoints/checkpoint_<step>.npz``."""
    return Path(run_dir) / CHECKPOINT_DIR / f"checkpoint_{int(step):012d}.npz"


def save_checkpoint(
    run_dir: str | Path,
    step: int,
    arrays: dict[str, np.ndarray],
    config_text: str,
    keep: int = 2,
) -> Path:
    """Write the checkpoint of ``step`` atomically; prune to the ``keep`` newest.

    Args:
        run_dir: the run folder.
        step: the completed step the arrays belong to.
        arrays: name -> array (``Simulation.state_dict()`` plus recorders).
        config_text: the resolved config (TOML), stored for verification.
        keep: number of checkpoints kept (>= 1).

    Returns:
        The path written.
    """
    folder = Path(run_dir) / CHECKPOINT_DIR
    folder.mkdir(parents=True, exist_ok=True)
    path = checkpoint_path(run_dir, step)
    payload = dict(arrays)
    payload["checkpoint_step"] = np.array(int(step), dtype=np.int64)
    save_arrays(path, payload, config_text)
    for old in list_checkpoints(run_dir)[:-keep]:
        with contextlib.suppress(OSError):
            old.unlink()
    return path


def save_arrays(path: str | Path, arrays: dict[str, np.ndarray], text: str) -> None:
    """Write ``arrays`` and ``text`` (stored as ``config_toml``) to the ``.npz``
    ``path`` atomically: temp file, fsync, rename, fsync of the folder."""
    path = Path(path)
    folder = path.parent
    payload = dict(arrays)
    payload["config_toml"] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **payload)  # type: ignore[arg-type]
            fh.flush()
            os.fsync(fh.fileno())
        _default_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(folder)


def list_checkpoints(run_dir: str | Path) -> list[Path]:
    """Complete checkpoints of a run folder, oldest first (temp files ignored)."""
    folder = Path(run_dir) / CHECKPOINT_DIR
    if not folder.is_dir():
        return []
    found = [p for p in folder.iterdir() if _NAME.match(p.name)]
    return sorted(found, key=lambda p: int(_NAME.match(p.name).group(1)))  # type: ignore[union-attr]


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest checkpoint, or None."""
    found = list_checkpoints(run_dir)
    return found[-1] if found else None


def load_checkpoint(path: str | Path) -> tuple[dict[str, np.ndarray], str]:
    """Read a checkpoint: (arrays, config_text)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    text = bytes(arrays.pop("config_toml")).decode("utf-8")
    return arrays, text

"""What the command line prints: the standard ``logging`` module, one handler.

Levels: ``--quiet`` shows warnings and errors only; the default adds the
command's own lines (derived quantities, progress, results, one line per
sweep member); ``--verbose`` adds debug lines (the derived quantities of a
run, checkpoints, worker set-up). Lines of level INFO and below go to
standard output, warnings (``warning: ...``) and errors (``error: ...``) to
standard error. The library logs under the ``vrheo`` logger and configures
nothing itself: this module attaches the handler for the ``vrheo`` command.
"""

from __future__ import annotations

import logging
import math
import sys
from typing import Any

log = logging.getLogger("vrheo.cli")

#: ``--quiet``, default, ``--verbose``
LEVELS = {-1: logging.WARNING, 0: logging.INFO, 1: logging.DEBUG}


class _ConsoleHandler(logging.Handler):
    """INFO and DEBUG to stdout as they are; WARNING and up to stderr, with
    their level as a prefix. Streams are looked up at each line (pytest and
    callers may swap them)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = record.getMessage()
            if record.levelno >= logging.WARNING:
                stream = sys.stderr
                msg = f"{record.levelname.lower()}: {msg}"
            else:
                stream = sys.stdout
            stream.write(msg + "\n")
            stream.flush()
        except Exception:  # pragma: no cover - logging must never raise
            self.handleError(record)


def setup_logging(verbosity: int = 0) -> None:
    """Attach the console handler to the ``vrheo`` logger at the level of
    ``verbosity`` (-1 quiet, 0 default, 1 verbose); idempotent."""
    root = logging.getLogger("vrheo")
    for h in [h for h in root.handlers if isinstance(h, _ConsoleHandler)]:
        root.removeHandler(h)
    root.addHandler(_ConsoleHandler())
    root.setLevel(LEVELS[max(-1, min(1, verbosity))])


def out(msg: str) -> None:
    """One line of the command's output (hidden by ``--quiet``)."""
    log.info(msg)


def debug(msg: str) -> None:
    """One line shown with ``--verbose``."""
    log.debug(msg)


def warn(msg: str) -> None:
    """A warning (always shown)."""
    log.warning(msg)


def err(msg: str) -> None:
    """An error (always shown)."""
    log.error(msg)


def verbose() -> bool:
    """Whether debug lines are shown."""
    return log.isEnabledFor(logging.DEBUG)


# -- progress display ------------------------------------------
def fmt(value: float, error: float | None) -> str:
    """``value +- error`` to the error's precision."""
    from ..analysis.report import format_value

    return format_value(value, error)


class PlainProgress:
    """One line per ~10 % of the run (for logs and pipes: no bar)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.next_fraction = 0.1

    def __call__(self, p) -> None:
        frac = p.step / max(p.end, 1)
        if frac + 1e-12 < self.next_fraction and p.step < p.end:
            return
        while self.next_fraction <= frac + 1e-12:
            self.next_fraction += 0.1
        out(progress_text(p, self.label))

    def close(self) -> None:
        """Nothing to close."""


class NoProgress:
    """``--quiet``: no progress lines."""

    def __call__(self, p) -> None:
        """Nothing shown."""

    def close(self) -> None:
        """Nothing to close."""


def progress_text(p, label: str = "") -> str:
    """One progress line: step, percentage, speed, time left, estimate."""
    eta = p.remaining_s
    eta_txt = f"{eta:.0f} s" if math.isfinite(eta) else "?"
    est = ""
    if p.estimate is not None:
        name, v, e = p.estimate
        est = f"  {name} = {fmt(v, e)}"
    return (
        f"{label}step {p.step}/{p.end} ({100 * p.step / max(p.end, 1):.0f}%)  "
        f"{p.steps_per_s:.3g} steps/s  ETA {eta_txt}{est}"
    )


class RichProgress:
    """A rich progress bar (interactive terminals, ``vrheo[progress]``)."""

    def __init__(self, label: str) -> None:
        from rich.progress import (
            BarColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} steps"),
            TextColumn("{task.fields[rate]}"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[estimate]}"),
        )
        self.task: Any = None  # rich's TaskID once the bar has a task
        self.label = label
        self.bar.start()

    def __call__(self, p) -> None:
        est = ""
        if p.estimate is not None:
            name, v, e = p.estimate
            est = f"{name} = {fmt(v, e)}"
        rate = f"{p.steps_per_s:.3g} steps/s"
        if self.task is None:
            self.task = self.bar.add_task(
                self.label, total=p.end, completed=p.step, rate=rate, estimate=est
            )
        else:
            self.bar.update(self.task, completed=p.step, rate=rate, estimate=est)

    def close(self) -> None:
        """Stop the live display."""
        self.bar.stop()


def progress(label: str):
    """The progress display: none with ``--quiet``, a rich bar on a terminal
    (when rich is installed), else plain lines."""
    if not log.isEnabledFor(logging.INFO):
        return NoProgress()
    if sys.stdout.isatty():
        try:
            return RichProgress(label)
        except ImportError:
            pass
    return PlainProgress(label)

"""Ctrl-C that cannot be lost.

CPython turns SIGINT into a ``KeyboardInterrupt`` raised wherever the
interpreter happens to be. When that is inside a finalizer or a weakref
callback (the garbage collector runs them at any allocation), CPython
prints "Exception ignored in ..." and carries on: the run went on to its
end and exited 0 although the user had pressed Ctrl-C (one clean-clone CI
run of the Ctrl-C test did). ``SigintLatch`` keeps the default behaviour
(the interrupt is raised at once) and also remembers it; the progress
callback, which the stepping loop calls about twice a second, raises it
again if it was swallowed.
"""

from __future__ import annotations

import signal
import threading
from typing import Any


class SigintLatch:
    """Context manager: SIGINT raises ``KeyboardInterrupt`` and sets
    ``seen``; the previous handler is restored on exit."""

    def __init__(self) -> None:
        self.seen = False
        self._previous: Any = None

    def _handler(self, signum: int, frame: Any) -> None:
        self.seen = True
        raise KeyboardInterrupt

    def __enter__(self) -> SigintLatch:
        # only the main thread may set handlers (an embedding program's
        # worker thread keeps its interpreter's)
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if a SIGINT came (again, if the first
        was swallowed)."""
        if self.seen:
            raise KeyboardInterrupt


class LatchedProgress:
    """A progress display that first checks the latch (``SigintLatch.check``)."""

    def __init__(self, inner: Any, latch: SigintLatch | None) -> None:
        self.inner = inner
        self.latch = latch

    def __call__(self, p: Any) -> None:
        if self.latch is not None:
            self.latch.check()
        self.inner(p)

    def close(self) -> None:
        self.inner.close()

"""Numba's on-disk cache of vrheo's kernels, keyed on all their sources.

Numba keys a cached kernel on the contents of the one file that defines it.
vrheo's kernels inline helpers from other files (the pair body, the segment
geometry, the list access), so an upgrade or an edit that changed only a
helper would load the old machine code from the cache, silently. This module
makes every vrheo kernel's cache key the hash of all of vrheo's source files
that use Numba: any change to any of them recompiles the kernels (once), and
nothing else does. The cache stays where Numba puts it (``__pycache__`` next
to the source, else the user-wide cache, else ``NUMBA_CACHE_DIR`` when set);
other packages' kernels are left to Numba's own rule.

Imported by ``vrheo/__init__.py`` before any kernel module, so that the
locators are in place when the kernels are decorated. It relies on
``numba.core.caching.CacheImpl._locator_classes``; where a Numba version
lacks it, ``install`` returns False and Numba's own rule applies.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from numba.core import caching

PACKAGE = Path(__file__).resolve().parent


@functools.lru_cache(maxsize=4)
def sources_stamp(root: Path = PACKAGE) -> bytes:
    """SHA-256 over the paths and contents of the ``.py`` files under
    ``root`` (vrheo's) that mention Numba (the only files a kernel can
    inline from)."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(b"\0")
            h.update(text)
    return h.digest()


def _is_vrheo(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(PACKAGE)
    except (OSError, ValueError):
        return False


class _SourcesStamp:
    """Mixin: only vrheo's files, stamped with ``sources_stamp``."""

    @classmethod
    def from_function(cls, py_func, py_file):  # type: ignore[no-untyped-def]
        if not _is_vrheo(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]

    def get_source_stamp(self) -> bytes:
        return sources_stamp()


class _UserProvided(_SourcesStamp, caching.UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR``, when set."""


class _InTree(_SourcesStamp, caching.InTreeCacheLocator):
    """``__pycache__`` next to the source."""


class _UserWide(_SourcesStamp, caching.UserWideCacheLocator):
    """The user-wide cache, for a source tree that is not writable."""


LOCATORS = (_UserProvided, _InTree, _UserWide)


def install() -> bool:
    """Put the locators first in Numba's list (once); False when this Numba
    has no such list."""
    classes = getattr(caching.CacheImpl, "_locator_classes", None)
    if not isinstance(classes, list):
        return False
    if classes[: len(LOCATORS)] != list(LOCATORS):
        classes[:0] = LOCATORS
    return True


INSTALLED = install()

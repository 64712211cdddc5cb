"""The kernels' on-disk cache is keyed on all of vrheo's Numba sources."""

from __future__ import annotations

from pathlib import Path

from numba import njit

from vrheo import kernel_cache
from vrheo.geometry.box import wrap_positions
from vrheo.physics.sdpd import compute_density


def test_vrheo_kernels_use_the_sources_stamp():
    assert kernel_cache.INSTALLED
    for kernel in (wrap_positions, compute_density):
        locator = kernel._cache._impl.locator
        assert isinstance(locator, kernel_cache.LOCATORS)
        assert locator.get_source_stamp() == kernel_cache.sources_stamp()


def test_other_kernels_keep_numbas_rule():
    @njit(cache=True)
    def twice(x):
        return 2 * x

    assert not isinstance(twice._cache._impl.locator, kernel_cache.LOCATORS)


def test_the_stamp_changes_with_any_numba_source_only(tmp_path: Path):
    (tmp_path / "kernel.py").write_text("from numba import njit\n# body\n")
    (tmp_path / "helper.py").write_text("import numba\nX = 1\n")
    (tmp_path / "docs.py").write_text("TEXT = 'plain'\n")
    before = kernel_cache.sources_stamp.__wrapped__(tmp_path)
    (tmp_path / "docs.py").write_text("TEXT = 'changed'\n")
    assert kernel_cache.sources_stamp.__wrapped__(tmp_path) == before
    (tmp_path / "helper.py").write_text("import numba\nX = 2\n")
    assert kernel_cache.sources_stamp.__wrapped__(tmp_path) != before

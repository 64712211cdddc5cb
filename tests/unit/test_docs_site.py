"""The documentation site builds with warnings as errors, and its generated
pages are current (docs/keys.md: test_keys; docs/examples.md here)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_examples_page_is_current():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from examples_page import page
    finally:
        sys.path.pop(0)
    assert (ROOT / "docs" / "examples.md").read_text() == page(), (
        "docs/examples.md is stale: python tools/examples_page.py > docs/examples.md"
    )


def test_site_builds_strict(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict"]
    r = subprocess.run(
        [*cmd, "-d", str(tmp_path / "site")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    for page in ("index.html", "theory/index.html", "api/index.html",
                 "coupling/index.html", "keys/index.html"):  # fmt: skip
        assert (tmp_path / "site" / page).exists(), page
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "MicroCell" in api and "Experiment" in api

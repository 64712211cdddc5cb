"""The README's Python examples run as printed (in a temporary folder)."""

from __future__ import annotations

import os
import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_python_blocks_run(tmp_path, capsys):
    assert len(BLOCKS) >= 2
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for code in BLOCKS:
            exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert (tmp_path / "runs" / "shear" / "results.json").exists()
    assert "eta_s_over_eta" in capsys.readouterr().out

"""Modules of src/ stay under ~700 lines and Python functions under 80 lines.

Numba kernels may be longer where splitting them would move sums out of
registers; the allowed ones are listed (ARCHITECTURE.md says why).
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "vrheo"
LONG_KERNELS = {"_row_by_part", "_one_bin_row", "bin_ik_stress"}


def _functions():
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                yield path, node


def test_modules_are_short():
    long = {
        p.relative_to(SRC).as_posix(): n
        for p in SRC.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 700
    }
    assert not long, long


def test_functions_are_short():
    long = []
    for path, node in _functions():
        n = node.end_lineno - node.lineno + 1
        jit = any("njit" in ast.unparse(d) for d in node.decorator_list)
        if n > 80 and not (jit and node.name in LONG_KERNELS):
            long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({n})")
    assert not long, long

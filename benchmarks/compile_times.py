"""A pytest plugin that times Numba's compiles: where a cold run's time goes.

Usage (an empty cache, so that every kernel compiles)::

    NUMBA_CACHE_DIR=$(mktemp -d) PYTHONPATH=benchmarks \\
        python -m pytest -p compile_times -m "not slow" -n 2

Each process (each pytest-xdist worker) listens to Numba's ``numba:compile``
events and writes ``benchmarks/results/compile_times_<worker>.json``: the
total wall time of its outermost compiles, and every compile (nested ones
too) with its function, argument types, depth and inclusive seconds, and the
test that triggered it. Compiles in subprocesses (CLI tests) are not seen.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numba.core.event as numba_event

OUT = Path(__file__).resolve().parent / "results"

_stack: list[tuple[str, str, float]] = []
_rows: list[dict] = []
_test = ["<collection>"]


def _name(data: dict | None) -> str:
    func = getattr((data or {}).get("dispatcher"), "py_func", None)
    if func is None:
        return "?"
    return f"{func.__module__}.{func.__qualname__}"


class _CompileListener(numba_event.Listener):
    def on_start(self, event):
        data = event.data or {}
        _stack.append((_name(data), str(data.get("args")), time.perf_counter()))

    def on_end(self, event):
        name, args, t0 = _stack.pop()
        _rows.append(
            {
                "function": name,
                "args": args[:200],
                "depth": len(_stack),
                "seconds": time.perf_counter() - t0,
                "test": _test[0],
            }
        )


numba_event.register("numba:compile", _CompileListener())


def pytest_runtest_setup(item):
    _test[0] = item.nodeid


def pytest_sessionfinish(session):
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    total = sum(r["seconds"] for r in _rows if r["depth"] == 0)
    OUT.mkdir(exist_ok=True)
    path = OUT / f"compile_times_{worker}.json"
    path.write_text(json.dumps({"total_seconds": total, "compiles": _rows}, indent=1))
    top = sorted((r for r in _rows if r["depth"] == 0), key=lambda r: -r["seconds"])
    lines = [f"numba compile time ({worker}): {total:.1f} s in {len(top)} compiles"]
    lines += [f"  {r['seconds']:7.1f} s  {r['function']}" for r in top[:8]]
    print("\n" + "\n".join(lines))

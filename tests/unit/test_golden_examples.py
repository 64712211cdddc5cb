"""Every example, run for a few dozen steps, reproduces its golden fingerprint.

The fingerprints (``tests/golden/examples.json``) hash the final state, the
results and the time series of each example; they guard refactors that must
not change behaviour. They were recorded with the library versions stored in
the file: floating-point results can change with NumPy, Numba or SciPy, so on
other versions the test is skipped and says why (re-record with
``python -m tests.golden.fingerprint --record`` after checking that the
change comes from the library, not from vrheo).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.golden.fingerprint import (
    GOLDEN,
    describe_mismatch,
    environment,
    example_files,
    run_example,
)

DOC = json.loads(GOLDEN.read_text())
FILES = example_files()


def test_every_example_has_a_golden_fingerprint():
    assert sorted(f.stem for f in FILES) == sorted(DOC["examples"])


def test_describe_mismatch_names_the_arrays_that_differ():
    want = {"state": "a", "results": "r", "arrays": {"sim/pos": "1", "sim/vel": "2"}}
    assert describe_mismatch(dict(want), want) == ""
    got = {"state": "b", "results": "r", "arrays": {"sim/pos": "1", "sim/vel": "3"}}
    text = describe_mismatch(got, want)
    assert "state" in text and "results" not in text
    assert "sim/vel" in text and "sim/pos" not in text


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_example_matches_golden_fingerprint(tmp_path, path, capsys):
    env = environment()
    if env != DOC["environment"]:
        pytest.skip(f"golden values recorded with {DOC['environment']}, here {env}")
    got = run_example(path, tmp_path / path.stem)
    capsys.readouterr()
    want = DOC["examples"][path.stem]
    assert got == want, describe_mismatch(got, want)


def test_golden_fingerprint_does_not_depend_on_numpys_avx512_paths(tmp_path):
    """NumPy takes AVX-512 paths for some functions (``arccos``, ``log``) on
    CPUs that have them, and those differ in the last bit: the fingerprints
    must not, or a golden recorded on one x86-64 machine fails on another.
    The chain example (orientation angles) with those paths switched off
    reproduces its golden fingerprint (on a CPU without AVX-512 the switch
    changes nothing and the test is the plain fingerprint test)."""
    import os
    import subprocess
    import sys

    env = environment()
    if env != DOC["environment"]:
        pytest.skip(f"golden values recorded with {DOC['environment']}, here {env}")
    path = next(f for f in FILES if f.stem == "polymer_solution")
    code = (
        "import json, sys; from pathlib import Path; "
        "from tests.golden.fingerprint import run_example; "
        "print(json.dumps(run_example(Path(sys.argv[1]), Path(sys.argv[2]))))"
    )
    run_env = dict(os.environ, NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SKX")
    out = subprocess.run(
        [sys.executable, "-c", code, str(path), str(tmp_path / "run")],
        env=run_env, capture_output=True, text=True,
        cwd=Path(__file__).resolve().parents[2],
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    want = DOC["examples"]["polymer_solution"]
    assert got == want, describe_mismatch(got, want)

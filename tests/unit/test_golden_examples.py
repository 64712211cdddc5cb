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

import pytest

from tests.golden.fingerprint import (
    GOLDEN,
    environment,
    example_files,
    run_example,
)

DOC = json.loads(GOLDEN.read_text())
FILES = example_files()


def test_every_example_has_a_golden_fingerprint():
    assert sorted(f.stem for f in FILES) == sorted(DOC["examples"])


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_example_matches_golden_fingerprint(tmp_path, path, capsys):
    env = environment()
    if env != DOC["environment"]:
        pytest.skip(f"golden values recorded with {DOC['environment']}, here {env}")
    got = run_example(path, tmp_path / path.stem)
    capsys.readouterr()
    assert got == DOC["examples"][path.stem]

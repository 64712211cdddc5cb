"""The resumable slow-tier runner (``tests.physics.slow_tier``) on a tiny test."""

import json

from tests.physics import slow_tier


def test_runner_records_each_test_and_skips_it_on_the_next_call(tmp_path, capsys):
    args = ["--out", str(tmp_path), "--jobs", "1", "--marker", "not slow"]
    args += ["--paths", "tests/unit/test_rng.py", "--tests", "test_particle_gaussians"]
    assert slow_tier.main(args) == 0
    recs = [json.loads(ln) for ln in (tmp_path / "summary.jsonl").open()]
    assert recs and all(r["passed"] and r["commit"] == slow_tier.commit() for r in recs)
    assert all("test_particle_gaussians" in r["test"] for r in recs)
    assert len(list((tmp_path / "logs").iterdir())) == len(recs)
    capsys.readouterr()
    assert slow_tier.main(args) == 0  # the same commit: nothing left to run
    assert "0 test(s) to run" in capsys.readouterr().out
    assert len((tmp_path / "summary.jsonl").read_text().splitlines()) == len(recs)
    n = len(recs)
    assert slow_tier.main([*args, "--rerun", "test_particle_gaussians"]) == 0
    assert f"{n} test(s) to run" in capsys.readouterr().out  # run again
    assert len((tmp_path / "summary.jsonl").read_text().splitlines()) == 2 * n

"""Body-force channel flows run from experiment files ([body_force]).

The examples ``reverse_poiseuille.toml`` and ``walled_poiseuille.toml`` as a
user runs them: the viscosity fitted to the block profiles
(``eta_poiseuille_over_eta``) against the fluid's own viscosity,
eta_s = (1.041 +- 0.010) eta (k -> 0), at the Student-t 3-sigma level of 16
blocks. The reverse-Poiseuille box has kh = 0.52, between k -> 0 and the
kh = 1.26 of the 4 x 4 box, where the fluid's viscosity is 1.027 +- 0.017:
1.4 % apart, inside this test's error bar. CI runs the reverse-Poiseuille example
(40 000 steps, about 1.5 min on 2 threads); the walled example (80 000
steps) is slow.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from vrheo.experiment import start_run
from vrheo.io.config import validate_experiment
from vrheo.measure.statistics import MeanWithError

from .checks import FLUID_ETA_OVER_INPUT, check_close, seed, t_sigma

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run_example(name: str, tmp_path: Path) -> MeanWithError:
    data = tomllib.loads((EXAMPLES / f"{name}.toml").read_text())
    data["run"]["seed"] = seed(data["run"]["seed"])
    data.setdefault("output", {})["report"] = False
    payload = start_run(validate_experiment(data), tmp_path / name)
    r = payload["results"]["eta_poiseuille_over_eta"]
    return MeanWithError(r["value"], r["error"], n=r["n_samples"])


@pytest.mark.validation
def test_reverse_poiseuille_experiment_file_ci(tmp_path):
    eta = run_example("reverse_poiseuille", tmp_path)
    check_close(
        "reverse Poiseuille (experiment file) eta/eta_in",
        eta,
        FLUID_ETA_OVER_INPUT,
        0.12,
        n_sigma=t_sigma(15),
    )


@pytest.mark.validation
@pytest.mark.slow
def test_walled_poiseuille_experiment_file(tmp_path):
    eta = run_example("walled_poiseuille", tmp_path)
    check_close(
        "walled Poiseuille (experiment file) eta/eta_in",
        eta,
        FLUID_ETA_OVER_INPUT,
        0.20,
        n_sigma=t_sigma(15),
    )

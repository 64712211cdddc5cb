"""Run folders: create, write outputs and checkpoints atomically, finish,
and resume bitwise from the newest checkpoint.

Layout of a run folder: ``vrheo.io.outputs``. Everything that can fail on the
input happens before the folder is created, so a refused run leaves nothing.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from ..errors import VrheoError
from ..extras import available, install_hint
from ..io.lock import LOCK_NAME, FolderInUse, FolderLock
from ..io.schema import ExperimentConfig
from ..measure.stress import PART_NAMES
from .core import Experiment, Progress
from .results import L2_CURVE, NOT_QUANTITIES

log = logging.getLogger(__name__)


def _can_write(what: str, module: str, final: bool) -> bool:
    """Whether ``module`` (an optional package) is installed; at the end of
    a run without it, a note that ``what`` was skipped."""
    if available(module):
        return True
    if final:
        log.warning("%s not written: %s is not installed (%s)", what, module,
                    install_hint(module))  # fmt: skip
    return False


class RunFolderError(VrheoError):
    """A run folder cannot be used (exists already, not a run, incomplete, in
    use by another process)."""


@contextlib.contextmanager
def locked(folder) -> Iterator[None]:
    """Hold ``folder``'s lock (``vrheo.io.lock``); another holder is refused
    with ``RunFolderError``."""
    try:
        lock = FolderLock(folder).acquire()
    except FolderInUse as exc:
        raise RunFolderError(str(exc)) from None
    try:
        yield
    finally:
        lock.release()


def _write_checkpoint(exp: Experiment, run_dir, config_text: str) -> None:
    from ..io.checkpoint import save_checkpoint

    path = save_checkpoint(
        run_dir,
        exp.step,
        exp.state_dict(),
        config_text,
        keep=exp.cfg.output.keep_checkpoints,
    )
    log.debug("checkpoint at step %d: %s", exp.step, path)
    # the partial outputs go with each checkpoint (a killed run still shows them)
    _write_outputs(exp, run_dir, final=False)


def _write_outputs(exp: Experiment, run_dir, final: bool) -> dict[str, Any]:
    from ..io.outputs import (
        PROFILES_NAME,
        RESULTS_NAME,
        SERIES_NAME,
        write_json,
        write_profiles,
        write_time_series,
    )

    cfg = exp.cfg
    res = exp.results()
    main, unit = exp.main_quantity()
    payload = {
        "experiment": cfg.name,
        "finished": final,
        "step": exp.step,
        "n_steps": exp.n_steps,
        "time": exp.sim.state.time,
        "dt": exp.sim.dt,
        "main_quantity": main,
        "results": {k: v for k, v in res.items() if k not in NOT_QUANTITIES},
        "performance": res.get("performance", {}),
        "derived": exp.derived.as_dict(),
    }
    if exp.chains is not None:
        payload["chains"] = exp.chain_summary()
    if L2_CURVE in res:  # the core velocity error against the samples
        payload[L2_CURVE] = res[L2_CURVE]
    if "protocol" in res:  # time-dependent protocols and Green-Kubo
        payload["protocol"] = res["protocol"]
    if cfg.units is not None:
        from ..io.outputs import UnitConverter

        conv = UnitConverter(cfg.units.model_dump(), cfg.geometry.dim)
        conv.convert_results(payload["results"])
        payload["units"] = cfg.units.model_dump()
    write_json(run_dir / RESULTS_NAME, payload)
    if cfg.output.time_series:
        write_time_series(run_dir / SERIES_NAME, exp.recorder.series())
        for name, curve in payload.get("protocol", {}).get("curves", {}).items():
            write_time_series(run_dir / f"curve_{name}.csv", curve)
    if (
        cfg.output.profiles
        and exp.recorder.prof_samples > 0
        and _can_write(PROFILES_NAME, "h5py", final)
    ):
        prof = exp.recorder.profiles()
        flow = cfg.flow
        if flow.preset == "planar_extension":
            from ..measure.profiles import trouton_profile

            # against the input eta: Newtonian 4 (paper Fig. 7b)
            prof["trouton_input"] = trouton_profile(
                prof["stress_total"], flow.epsilon_dot, cfg.fluid.eta
            )
        attrs = {
            "axis": cfg.measurement.profile_axis,
            "n_samples": exp.recorder.prof_samples,
            "stress_parts": ",".join(PART_NAMES),
            "region_lo": exp.recorder.lo[: cfg.geometry.dim],
            "region_hi": exp.recorder.hi[: cfg.geometry.dim],
            "step": exp.step,
        }
        from ..io.outputs import profile_layout

        dims, units, coords = profile_layout(
            cfg.measurement.profile_axis, cfg.geometry.dim, list(PART_NAMES)
        )
        write_profiles(run_dir / PROFILES_NAME, prof, attrs, dims, units, coords)
    return payload


def _finish(exp: Experiment, run_dir, config_text: str) -> dict[str, Any]:
    from ..io.outputs import MANIFEST_NAME, read_json, write_json

    payload = _write_outputs(exp, run_dir, final=True)
    np.savez(run_dir / "final_state.npz", **exp.state_dict())  # type: ignore[arg-type]
    man = read_json(run_dir / MANIFEST_NAME)
    man["status"] = "finished"
    man["finished_step"] = exp.step
    write_json(run_dir / MANIFEST_NAME, man)
    if exp.cfg.output.report and _can_write("report.html", "matplotlib", True):
        from ..analysis.report import write_report

        write_report(run_dir)
    return payload


def prepare_run_dir(run_dir, overwrite: bool = False, remove: bool = True):
    """Check that ``run_dir`` can receive a new run (does not create it).

    With ``overwrite`` an existing run folder is removed (only if ``remove``;
    else only checked, so that the caller can remove it once the new run is
    known to build)."""
    import shutil
    from pathlib import Path

    from ..io.outputs import MANIFEST_NAME

    run_dir = Path(run_dir)
    if run_dir.exists() and any(p.name != LOCK_NAME for p in run_dir.iterdir()):
        if not overwrite:
            raise RunFolderError(
                f"run folder {run_dir} exists and is not empty: choose another "
                "--out, pass --overwrite, or continue it with `vrheo resume`"
            )
        if not (run_dir / MANIFEST_NAME).exists():
            raise RunFolderError(
                f"--overwrite refused: {run_dir} is not a vrheo run folder "
                f"(no {MANIFEST_NAME})"
            )
        if remove:  # everything but the lock this process may hold
            for p in run_dir.iterdir():
                if p.name == LOCK_NAME:
                    continue
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
    return run_dir


def start_run(
    experiment: ExperimentConfig | Experiment,
    run_dir,
    progress: Callable[[Progress], None] | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Create ``run_dir``, run the experiment to its end, write the outputs.

    ``experiment`` is a validated config (built here) or an
    :class:`Experiment` that has not run yet (built in Python, e.g. by
    :meth:`Experiment.from_parts`). Everything that can fail on the input
    (validation, the engine's checks) happens before the folder is created,
    so a refused run leaves nothing.
    """
    from pathlib import Path

    run_dir = prepare_run_dir(Path(run_dir), overwrite, remove=False)
    if isinstance(experiment, Experiment):
        exp = experiment
        if exp.step != 0:
            raise RunFolderError(
                f"the experiment has already run {exp.step} steps: a run folder "
                "starts from step 0 (build a new Experiment)"
            )
    else:
        exp = Experiment(experiment)  # may raise ConfigError: nothing touched
    with locked(run_dir):
        return _start(exp, run_dir, overwrite, progress)


def _start(exp: Experiment, run_dir, overwrite: bool, progress) -> dict[str, Any]:
    """:func:`start_run` once the experiment is built and the folder locked."""
    from ..io.checkpoint import atomic_write_text
    from ..io.outputs import CONFIG_NAME, MANIFEST_NAME, provenance, write_json
    from ..io.sweep_config import dumps_toml

    cfg = exp.cfg
    prepare_run_dir(run_dir, overwrite)  # the old run goes only now
    config_text = dumps_toml(cfg)
    exp.open_trajectory(run_dir)
    atomic_write_text(run_dir / CONFIG_NAME, config_text)
    man = provenance(cfg.run.seed, exp.threads)
    man.update(
        {
            "status": "running",
            "n_steps": exp.n_steps,
            "dt": exp.sim.dt,
            "n_particles": exp.sim.state.n,
        }
    )
    write_json(run_dir / MANIFEST_NAME, man)
    if exp.trajectory is not None:
        exp.trajectory.append(exp.sim.state)  # frame 0
    exp.run_to(
        progress=progress,
        checkpoint=lambda e: _write_checkpoint(e, run_dir, config_text),
    )
    return _finish(exp, run_dir, config_text)


def load_run_config(run_dir) -> ExperimentConfig:
    """The resolved config of a run folder."""
    from pathlib import Path

    from ..io.config import load_experiment
    from ..io.outputs import CONFIG_NAME

    path = Path(run_dir) / CONFIG_NAME
    if not path.exists():
        raise RunFolderError(f"{run_dir} is not a vrheo run folder (no {CONFIG_NAME})")
    return load_experiment(path)


def resume_run(
    run_dir, progress: Callable[[Progress], None] | None = None
) -> dict[str, Any]:
    """Continue ``run_dir`` from its newest checkpoint to the configured end.

    The result equals the uninterrupted run bitwise (same thread count). A run
    without a checkpoint restarts from step 0; a finished run is left as is.
    """
    from pathlib import Path

    run_dir = Path(run_dir)
    cfg = load_run_config(run_dir)
    with locked(run_dir):
        return _resume(cfg, run_dir, progress)


def _resume(cfg: ExperimentConfig, run_dir, progress) -> dict[str, Any]:
    """:func:`resume_run` once the folder is locked."""
    from ..io.checkpoint import latest_checkpoint, load_checkpoint
    from ..io.outputs import MANIFEST_NAME, RESULTS_NAME, read_json, write_json
    from ..io.sweep_config import dumps_toml

    man_path = run_dir / MANIFEST_NAME
    man = read_json(man_path) if man_path.exists() else {}
    if man.get("status") == "finished" and (run_dir / RESULTS_NAME).exists():
        return read_json(run_dir / RESULTS_NAME)
    exp = Experiment(cfg, run_dir=run_dir)
    config_text = dumps_toml(cfg)
    ckpt = latest_checkpoint(run_dir)
    if ckpt is not None:
        arrays, saved_text = load_checkpoint(ckpt)
        if saved_text != config_text:
            raise RunFolderError(
                f"{ckpt} was written for another config than "
                f"{run_dir}/config.resolved.toml"
            )
        exp.load_state_dict(arrays)
    if exp.trajectory is not None:
        exp.trajectory.truncate(exp.step)
    resumes = man.get("resumed_at_steps", [])
    man.update({"status": "running", "resumed_at_steps": [*resumes, exp.step]})
    write_json(man_path, man)
    exp.run_to(
        progress=progress,
        checkpoint=lambda e: _write_checkpoint(e, run_dir, config_text),
    )
    return _finish(exp, run_dir, config_text)

"""The ``vrheo`` command line: check, run, resume, report, sweep.

Thin layer: parse the arguments, load the experiment file, call
``vrheo.experiment``, print, and exit with a code:

* 0: success;
* 1: the simulation failed (e.g. it became unstable);
* 2: bad input (a problem in the experiment file, one line per problem naming
  the key, the value and what is allowed; an unusable run folder). Nothing is
  written in that case;
* 130: interrupted (Ctrl-C); the run folder resumes from its last checkpoint.

Usage::

    vrheo check examples/simple_shear.toml
    vrheo run examples/simple_shear.toml [--out DIR] [--steps N]
    vrheo resume RUN_DIR
    vrheo report RUN_DIR
    vrheo calibrate examples/simple_shear.toml [--decay-steps N] [--bc-steps N]
    vrheo sweep examples/flow_curve.toml [--out DIR] [--workers N]
                [--scheduler ADDRESS]
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import Any

from .console import debug as _debug
from .console import err as _err
from .console import fmt as _fmt
from .console import out as _out
from .console import progress as _console_progress
from .console import setup_logging
from .console import warn as _warn
from .interrupt import LatchedProgress, SigintLatch

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

#: the SIGINT latch of the running ``main`` (empty outside it)
_LATCH: list[SigintLatch] = []


def _progress(label: str) -> LatchedProgress:
    """The console's progress display, raising a swallowed Ctrl-C again
    (``cli.interrupt``)."""
    return LatchedProgress(_console_progress(label), _LATCH[-1] if _LATCH else None)


# -- loading ------------------------------------------
def _load(path: str, steps: int | None = None):
    """Validated config (with --steps applied) or None after printing problems."""
    from ..io.config import ConfigProblems, load_experiment, physics_warnings

    try:
        cfg = load_experiment(path)
        if steps is not None:
            if steps < 1:
                from ..io.config import Problem

                raise ConfigProblems(
                    [Problem("--steps", steps, "an integer >= 1")], path
                )
            from ..io.config import override_steps, validate_experiment

            # a short trial run keeps the second half as production
            data = override_steps(cfg.model_dump(), steps)

            cfg = validate_experiment(data, Path(path).parent)
    except ConfigProblems as exc:
        for line in exc.lines():
            _err(line)
        return None
    for w in physics_warnings(cfg):
        _warn(w)
    return cfg


# -- printing results ------------------------------------------
def _print_results(payload: dict, run_dir: Path | None = None) -> None:
    res = payload.get("results", {})
    main = payload.get("main_quantity")
    if run_dir is not None:
        _out(f"run folder: {run_dir}")
    for k, v in res.items():
        star = "  <- main" if k == main else ""
        phys = ""
        if "physical" in v and v["physical"]["unit"]:
            p = v["physical"]
            phys = f"  [{_fmt(p['value'], p['error'])} {p['unit']}]"
        few = ""
        n_eff = v.get("n_eff")
        if n_eff is not None and math.isfinite(n_eff) and n_eff < 20:
            few = f"  (only {n_eff:.0f} independent samples: error unreliable)"
        _out(
            f"  {k:<14} = {_fmt(v['value'], v['error'])} {v.get('unit', '')}"
            f"{phys}{star}{few}"
        )
    perf = payload.get("performance", {})
    if perf:
        _out(
            f"  performance: {perf['steps_per_s']:.0f} steps/s, "
            f"{perf['particle_steps_per_s']:.3g} particle-steps/s on "
            f"{perf['threads']} thread(s)"
        )


def _print_chains(c: dict, show=_out) -> None:
    kind = "melt" if c["phi_p"] == 1.0 else f"solution, phi_p = {c['phi_p']:g}"
    show(
        f"  chains             = {c['n_chains']} x N = {c['N']} beads ({kind}): "
        f"{c['n_chain_beads']} chain beads (type chain), {c['n_solvent']} "
        f"solvent, {c['n_bonds']} FENE bonds"
    )
    show(f"  FENE               k = {c['k']:.4g}   lambda_max = {c['lambda_max']:.4g}")


def _print_derived(cfg, d, show=_out) -> None:
    show(f"experiment: {cfg.name}   ({d.dim}D)")
    show(f"  kernel support h   = {d.h:g}   dx = {d.dx:g}   h/dx = {d.h / d.dx:g}")
    show(f"  particle mass m    = {d.mass:.6g}")
    show(
        "  box                = "
        + " x ".join(f"{x:g}" for x in d.box_lengths)
        + "   core = "
        + " x ".join(f"{x:g}" for x in d.core_lengths)
    )
    show(f"  particles N        = {d.n_particles}")
    if d.chains is not None:
        _print_chains(d.chains, show)
    if d.region_counts is not None:
        c = d.region_counts
        show(
            f"  N_core / N_bc / N_0 = {c['N_core']} / {c['N_bc']} / {c['N_0']}   "
            f"overhead N_0/N_core = {c['buffer_overhead']:.3g}, "
            f"(N_bc+N_0)/N_core = {c['total_overhead']:.3g}"
        )
    show(
        f"  dt                 = {d.dt:.4g}   (recommended <= {d.dt_recommended:.4g}, "
        f"stability limit {d.dt_stability:.4g})"
    )
    show(
        f"  steps              = {d.n_steps}   simulated time = {d.simulated_time:.4g}"
    )
    if any(any(r) for r in d.gradient):
        show(f"  velocity gradient L = {d.gradient}")
    pe = f"{d.Pe:.4g}" if math.isfinite(d.Pe) else "inf (kT = 0)"
    show(f"  U = {d.U:.4g}   Re = {d.Re:.4g}   Ma = {d.Ma:.4g}   Pe = {pe}")
    if cfg.protocol.kind != "steady" or cfg.protocol.drive != "boundary":
        from ..io.derived import protocol_numbers

        num = protocol_numbers(cfg, d.dt, d.n_steps)
        shown = ", ".join(
            f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
            for k, v in num.items()
            if v is not None
        )
        show(f"  protocol: {shown}")


def _debug_derived(cfg) -> None:
    """With ``--verbose``: the derived quantities, as ``vrheo check`` prints."""
    from .console import verbose

    if verbose():
        from ..experiment import derive

        _debug("derived quantities of this run:")
        _print_derived(cfg, derive(cfg), show=_debug)


# -- commands ------------------------------------------
def cmd_check(args) -> int:
    """Validate a file and print the derived quantities without running."""
    from ..errors import ConfigError
    from ..experiment import derive

    if args.sweep or _has_sweep(args.file):
        return _check_sweep(args.file)
    cfg = _load(args.file, args.steps)
    if cfg is None:
        return EXIT_BAD_INPUT
    try:
        d = derive(cfg)
    except ConfigError as exc:
        _err(f"{args.file}: {exc}")
        return EXIT_BAD_INPUT
    _print_derived(cfg, d)
    _out("ok: the file is valid")
    return EXIT_OK


def _has_sweep(path: str) -> bool:
    from ..io.config import ConfigProblems, read_mapping

    try:
        return "sweep" in read_mapping(path)
    except ConfigProblems:
        return False


def _check_sweep(path: str) -> int:
    from ..io.config import ConfigProblems
    from ..io.sweep_config import load_sweep

    try:
        spec, members = load_sweep(path)
    except ConfigProblems as exc:
        for line in exc.lines():
            _err(line)
        return EXIT_BAD_INPUT
    _out(
        f"sweep of {len(members)} members ({spec['mode']}, "
        f"{spec['replicas']} replica(s)):"
    )
    for m in members:
        _out(f"  {m.name}")
    counts: dict[tuple, dict[str, Any]] = {}
    for m in members:
        if m.config.fluid.chains is None:
            continue
        from ..io.derived import chain_counts, lattice_count

        c = chain_counts(m.config, lattice_count(m.config))
        if c is not None:
            counts.setdefault(tuple(sorted(c.items())), c)
    for c in counts.values():  # one line per distinct chain set-up
        _print_chains(c)
    _out("ok: the sweep file is valid")
    return EXIT_OK


def cmd_run(args) -> int:
    """Run an experiment file into a run folder."""
    from ..errors import ConfigError, SimulationUnstable
    from ..experiment import RunFolderError, start_run

    cfg = _load(args.file, args.steps)
    if cfg is None:
        return EXIT_BAD_INPUT
    out = Path(args.out) if args.out else Path("runs") / Path(args.file).stem
    _debug_derived(cfg)
    prog = _progress(f"{cfg.name} ")
    try:
        payload = start_run(cfg, out, progress=prog, overwrite=args.overwrite)
    except (ConfigError, RunFolderError) as exc:
        prog.close()
        _err(str(exc))
        return EXIT_BAD_INPUT
    except SimulationUnstable as exc:
        prog.close()
        _err(f"the simulation became unstable: {exc}")
        return EXIT_FAILED
    except KeyboardInterrupt:
        prog.close()
        _err(
            f"interrupted; continue from the last checkpoint with `vrheo resume {out}`"
        )
        return EXIT_INTERRUPTED
    prog.close()
    _print_results(payload, out)
    return EXIT_OK


def cmd_resume(args) -> int:
    """Continue a run folder from its last checkpoint."""
    from ..errors import ConfigError, SimulationUnstable
    from ..experiment import RunFolderError, resume_run
    from ..io.config import ConfigProblems

    prog = _progress(f"{Path(args.run_dir).name} ")
    try:
        payload = resume_run(args.run_dir, progress=prog)
    except ConfigProblems as exc:
        prog.close()
        for line in exc.lines():
            _err(line)
        return EXIT_BAD_INPUT
    except (ConfigError, RunFolderError) as exc:
        prog.close()
        _err(str(exc))
        return EXIT_BAD_INPUT
    except SimulationUnstable as exc:
        prog.close()
        _err(f"the simulation became unstable: {exc}")
        return EXIT_FAILED
    except KeyboardInterrupt:
        prog.close()
        _err(f"interrupted; continue with `vrheo resume {args.run_dir}`")
        return EXIT_INTERRUPTED
    prog.close()
    _print_results(payload, Path(args.run_dir))
    return EXIT_OK


def cmd_report(args) -> int:
    """Rebuild report.html of a run (or sweep) folder."""
    from ..extras import require

    require("matplotlib", "vrheo report")
    from ..analysis.report import write_report
    from ..io.outputs import CONFIG_NAME

    run_dir = Path(args.run_dir)
    if not (
        (run_dir / CONFIG_NAME).exists() or (run_dir / "sweep_results.json").exists()
    ):
        _err(f"{run_dir} is not a vrheo run or sweep folder")
        return EXIT_BAD_INPUT
    path = write_report(run_dir)
    _out(f"report: {path}")
    return EXIT_OK


def _batch_spec(args) -> dict:
    """``run_sweep``'s ``batch`` from ``--batch``, ``--jobs``, ``--batch-option``
    (numbers parsed; raises ``ConfigError`` on a malformed option)."""
    from ..errors import ConfigError

    opts: dict = {}
    for item in args.batch_option:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError("--batch-option", item, "KEY=VALUE")
        try:
            opts[key] = int(value)
        except ValueError:
            try:
                opts[key] = float(value)
            except ValueError:
                opts[key] = value
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "an integer >= 1")
    return {"system": args.batch, "jobs": args.jobs, "options": opts}


def _print_job_script(batch: dict) -> int:
    """Print the job script of ``batch`` (nothing submitted)."""
    from ..errors import ConfigError
    from ..experiment.sweep import batch_cluster

    if batch["system"] == "local":
        _err("--print-job-script: the local stand-in has no job script")
        return EXIT_BAD_INPUT
    try:
        cluster = batch_cluster(batch["system"], batch["options"])
    except ConfigError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    try:
        print(cluster.job_script())
    finally:
        cluster.close()
    return EXIT_OK


def cmd_sweep(args) -> int:
    """Run a sweep file's members in parallel on Dask and assemble the table."""
    from ..errors import ConfigError
    from ..experiment import RunFolderError, run_sweep
    from ..io.config import ConfigProblems
    from ..io.sweep_config import load_sweep

    try:
        spec, members = load_sweep(args.file)
    except ConfigProblems as exc:
        for line in exc.lines():
            _err(line)
        return EXIT_BAD_INPUT
    out = Path(args.out) if args.out else Path("runs") / Path(args.file).stem
    batch = None
    if args.batch is not None:
        try:
            batch = _batch_spec(args)
        except ConfigError as exc:
            _err(str(exc))
            return EXIT_BAD_INPUT
        if args.print_job_script:
            return _print_job_script(batch)
    try:
        summary = run_sweep(
            spec,
            members,
            out,
            scheduler=args.scheduler,
            n_workers=args.workers,
            steps=args.steps,
            log=_out,
            batch=batch,
        )
    except (RunFolderError, ConfigError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _err(
            f"interrupted; run the same `vrheo sweep {args.file} --out {out}` to "
            "continue (finished members are kept, the others resume)"
        )
        return EXIT_INTERRUPTED
    failed = [r for r in summary["table"] if r.get("status") != "finished"]
    qty = summary.get("main_quantity")
    for r in summary["table"]:
        v = r.get("results", {}).get(qty, {})
        val = _fmt(v.get("value", math.nan), v.get("error")) if v else r.get("status")
        _out(f"  {r['member']:<32} {qty} = {val}")
    _out(f"sweep results: {out / 'sweep_results.json'}")
    return EXIT_FAILED if failed else EXIT_OK


def cmd_calibrate(args) -> int:
    """Velocity-decay (N_u) and Omega_bc imposition (l_bc) checks."""
    from ..errors import ConfigError, SimulationUnstable
    from ..experiment import calibrate

    cfg = _load(args.file)
    if cfg is None:
        return EXIT_BAD_INPUT
    try:
        res = calibrate(cfg, args.decay_steps, args.bc_steps)
    except ConfigError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    except SimulationUnstable as exc:
        _err(f"the simulation became unstable: {exc}")
        return EXIT_FAILED
    d = res["decay"]
    _out(f"velocity decay (reverse Poiseuille, |v|_0 = {d['v_max']:.3g}):")
    steps, ratio = d["steps"], d["ratio"]
    stride = max(1, len(steps) // 10)
    for s_, r_ in list(zip(steps, ratio, strict=True))[::stride]:
        _out(f"  step {s_:>6}   <|v|>/|v|_0 = {r_:.4f}")
    _out(f"  relaxation time = {d['relaxation_time']:.4g}")
    _out(
        f"  N_u <= {d['N_u']} steps keeps the imposed velocity within 5 %"
        f" (configured N_u = {cfg.flow.N_u})"
    )
    bc = res["bc"]
    if bc is not None:
        verdict = "passes" if bc["passed"] >= 1 else "FAILS"
        _out(
            f"Omega_bc check (l_bc = {bc['l_bc']:g}): <v.v_bar>/|v_bar|^2 = "
            f"{bc['ratio']:.4f} (min per bin {bc['min_bin_ratio']:.3f}, "
            f"{100 * bc['fraction_ok']:.0f}% of bins >= 0.95): {verdict} the "
            "criterion <|v|> > 0.95 |v_bar|"
        )
    if args.json:
        from ..io.outputs import write_json

        write_json(args.json, res)
    return EXIT_OK


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run paper-reproduction items (``vrheo reproduce ITEM [--quick]``)."""
    from ..reproduce import ITEMS, run_item

    if args.list or not args.items:
        for name, item in ITEMS.items():
            print(f"{name:<10} {item.figure:<10} {item.title}")
        return EXIT_OK
    names = list(ITEMS) if args.items == ["all"] else args.items
    unknown = [n for n in names if n not in ITEMS]
    if unknown:
        allowed = ", ".join(ITEMS)
        _err(f"item = {unknown[0]!r} is not allowed: one of {allowed} or all")
        return EXIT_BAD_INPUT
    root = Path(args.out) if args.out else Path("runs") / "reproduce"
    for name in names:
        out = root / (f"{name}_quick" if args.quick else name)
        _out(f"{name}: {ITEMS[name].figure}, {ITEMS[name].title} -> {out}")
        try:
            res = run_item(name, out, quick=args.quick, workers=args.workers)
        except KeyboardInterrupt:
            _err(f"interrupted; run the same command to continue ({out})")
            return EXIT_INTERRUPTED
        except RuntimeError as exc:
            _err(f"{name}: {exc}")
            return EXIT_FAILED
        for r in res.rows:
            val = _fmt(r.value, r.error)
            _out(f"  {r.quantity}: {val}  (paper: {r.paper})  {r.note}")
    return EXIT_OK


def cmd_keys(args: argparse.Namespace) -> int:
    """Print every experiment-file key, from the schema (``vrheo keys``)."""
    from ..io.keys import keys_markdown, keys_text

    print(keys_markdown() if args.markdown else keys_text())
    return EXIT_OK


# -- entry point ------------------------------------------
def _add_sweep_parser(sub, common: argparse.ArgumentParser) -> None:
    """The ``sweep`` subcommand and its options."""
    w = sub.add_parser(
        "sweep", parents=[common], help="run a sweep of experiments on Dask"
    )
    w.add_argument("file")
    w.add_argument("--out", default=None, help="sweep folder (default runs/<name>)")
    w.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler (default: a local "
        "cluster on this machine's cores)",
    )
    w.add_argument(
        "--workers",
        type=int,
        default=None,
        help="workers of the local cluster (default: the cores)",
    )
    w.add_argument(
        "--steps", type=int, default=None, help="override run.steps of every member"
    )
    w.add_argument(
        "--batch",
        default=None,
        choices=("slurm", "pbs", "local"),
        help="submit the members as batch jobs through dask-jobqueue (one "
        "single-threaded worker per job; local: a stand-in on this machine)",
    )
    w.add_argument(
        "--jobs", type=int, default=None, help="batch jobs (default: one per member)"
    )
    w.add_argument(
        "--batch-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a dask-jobqueue option of every job, e.g. queue=short, "
        "account=proj, walltime=02:00:00, memory=4GB (repeatable)",
    )
    w.add_argument(
        "--print-job-script",
        action="store_true",
        help="print the batch job script and exit (nothing is submitted)",
    )
    w.set_defaults(fn=cmd_sweep)


def _add_verbosity(p: argparse.ArgumentParser, default: Any) -> None:
    """``--quiet`` / ``--verbose`` (before or after the subcommand)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "-q",
        "--quiet",
        dest="verbosity",
        action="store_const",
        const=-1,
        default=default,
        help="show warnings and errors only",
    )
    g.add_argument(
        "-v",
        "--verbose",
        dest="verbosity",
        action="store_const",
        const=1,
        default=default,
        help="also show debug lines (derived quantities, checkpoints, workers)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser."""
    from .. import __version__

    p = argparse.ArgumentParser(
        prog="vrheo", description="vrheo, a virtual rheometer (SDPD)."
    )
    p.add_argument("--version", action="version", version=f"vrheo {__version__}")
    _add_verbosity(p, 0)
    common = argparse.ArgumentParser(add_help=False)
    _add_verbosity(common, argparse.SUPPRESS)  # keeps the value given before
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser(
        "check", parents=[common], help="validate a file, print derived quantities"
    )
    c.add_argument("file")
    c.add_argument("--steps", type=int, default=None, help="override run.steps")
    c.add_argument("--sweep", action="store_true", help="check a sweep file")
    c.set_defaults(fn=cmd_check)

    r = sub.add_parser("run", parents=[common], help="run an experiment file")
    r.add_argument("file")
    r.add_argument("--out", default=None, help="run folder (default runs/<name>)")
    r.add_argument(
        "--steps",
        type=int,
        default=None,
        help="override run.steps (a trial run: if the equilibration "
        "is not shorter, it becomes steps // 2)",
    )
    r.add_argument(
        "--overwrite", action="store_true", help="replace an existing run folder"
    )
    r.set_defaults(fn=cmd_run)

    s = sub.add_parser(
        "resume", parents=[common], help="continue a run from its last checkpoint"
    )
    s.add_argument("run_dir")
    s.set_defaults(fn=cmd_resume)

    t = sub.add_parser(
        "report", parents=[common], help="rebuild report.html of a run folder"
    )
    t.add_argument("run_dir")
    t.set_defaults(fn=cmd_report)

    _add_sweep_parser(sub, common)
    k = sub.add_parser(
        "calibrate", parents=[common], help="velocity-decay and l_bc checks"
    )
    k.add_argument("file")
    k.add_argument("--decay-steps", type=int, default=200)
    k.add_argument("--bc-steps", type=int, default=1000)
    k.add_argument("--json", default=None, help="also write the numbers here")
    k.set_defaults(fn=cmd_calibrate)
    q = sub.add_parser("reproduce", parents=[common], help="redo a paper figure")
    q.add_argument("items", nargs="*", help="item names (--list), or all")
    q.add_argument("--list", action="store_true", help="list the items")
    q.add_argument(
        "--quick", action="store_true", help="the under-a-minute pipeline check"
    )
    q.add_argument("--out", default=None, help="folder (default runs/reproduce)")
    q.add_argument("--workers", type=int, default=1, help="parallel points (Dask)")
    q.set_defaults(fn=cmd_reproduce)
    y = sub.add_parser(
        "keys", parents=[common], help="every experiment-file key, from the schema"
    )
    y.add_argument(
        "--markdown", action="store_true", help="as a markdown table (docs/keys.md)"
    )
    y.set_defaults(fn=cmd_keys)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vrheo`` script; returns the exit code."""
    from ..extras import MissingPackage

    args = build_parser().parse_args(argv)
    setup_logging(args.verbosity)
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = lambda m, *a, **k: _warn(str(m))  # one line each
        try:
            with SigintLatch() as latch:
                _LATCH.append(latch)
                rc = int(args.fn(args))
        except MissingPackage as exc:  # raised before anything is written
            _err(str(exc))
            return EXIT_BAD_INPUT
        finally:
            if _LATCH:
                _LATCH.pop()
    if rc == EXIT_INTERRUPTED:
        _forget_unhandled_interrupt()
    return rc


def _forget_unhandled_interrupt() -> None:
    """Clear CPython's "unhandled KeyboardInterrupt" exit flag.

    When Ctrl-C lands while the interpreter evaluates source text nested in
    a call (``exec`` of a string, which library code uses), CPython 3.11
    marks the interrupt as unhandled although ``cmd_run`` catches it, and at
    exit kills the process with SIGINT instead of exiting with 130: one
    Ctrl-C in four of the tiny test run did, none of 16 after this. Every
    evaluation of a string resets the flag as it starts, so one empty
    ``exec`` clears it.
    """
    exec("pass")  # a constant string, run for its side effect


if __name__ == "__main__":
    sys.exit(main())

"""Sweep files (``[sweep]``: grid or zip of overrides, replicas) and the
resolved config written back as TOML."""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config import read_mapping, validate_experiment
from .problems import ConfigProblems, Problem
from .schema import ExperimentConfig


@dataclass(frozen=True)
class SweepMember:
    """One experiment of a sweep: its name, overrides and validated config."""

    name: str
    overrides: dict[str, Any]
    replica: int
    config: ExperimentConfig


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _set_path(d: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
        if not isinstance(cur, dict):
            raise KeyError(key)
    cur[parts[-1]] = value


def _member_name(overrides: dict[str, Any], replica: int) -> str:
    parts = [
        f"{k.split('.')[-1]}={v:g}"
        if isinstance(v, float)
        else f"{k.split('.')[-1]}={v}"
        for k, v in overrides.items()
    ]
    parts.append(f"r{replica}")
    return "_".join(parts).replace("/", "-")


def load_sweep(path: str | Path) -> tuple[dict[str, Any], list[SweepMember]]:
    """Load a sweep file: an experiment plus a ``[sweep]`` section.

    ``[sweep]`` holds ``mode`` ("grid": every combination, default; "zip":
    the lists element by element), ``replicas`` (independent seeds
    ``run.seed + r``) and dotted keys with lists of values, e.g.
    ``"flow.gamma_dot" = [0.5, 1, 2, 4]`` (or a nested table). Returns the
    sweep spec and the validated members; every problem of every member is
    collected into one ConfigProblems.
    """
    import itertools

    p = Path(path)
    data = read_mapping(p)
    spec = data.pop("sweep", None)
    if not isinstance(spec, dict):
        raise ConfigProblems([Problem("sweep", spec, "a [sweep] table")], str(p))
    spec = dict(spec)
    mode = spec.pop("mode", "grid")
    replicas = spec.pop("replicas", 1)
    problems: list[Problem] = []
    if mode not in ("grid", "zip"):
        problems.append(Problem("sweep.mode", mode, "'grid' or 'zip'"))
    if isinstance(replicas, bool) or not isinstance(replicas, int) or replicas < 1:
        problems.append(Problem("sweep.replicas", replicas, "an integer >= 1"))
    axes = _flatten(spec)
    for k, v in axes.items():
        if not isinstance(v, list) or not v:
            problems.append(Problem(f"sweep.{k}", v, "a non-empty list of values"))
    if (
        mode == "zip"
        and len({len(v) for v in axes.values() if isinstance(v, list)}) > 1
    ):
        problems.append(Problem("sweep", sorted(axes), "lists of equal length (zip)"))
    if problems:
        raise ConfigProblems(problems, str(p))
    keys = list(axes)
    combos = (
        list(itertools.product(*axes.values()))
        if mode == "grid"
        else list(zip(*axes.values(), strict=True))
    )
    if not keys:
        combos = [()]
    members: list[SweepMember] = []
    seen: set[str] = set()
    for combo in combos:
        overrides = dict(zip(keys, combo, strict=True))
        for r in range(replicas):
            d = copy.deepcopy(data)
            try:
                for k, v in overrides.items():
                    _set_path(d, k, v)
                seed = d.setdefault("run", {}).get("seed", 0)
                if isinstance(seed, int):
                    d["run"]["seed"] = seed + r
                cfg = validate_experiment(d, p.parent)
            except KeyError as exc:
                problems.append(Problem(f"sweep.{exc.args[0]}", "...", "a key path"))
                continue
            except ConfigProblems as exc:
                tag = ", ".join(f"{k}={v}" for k, v in overrides.items())
                for prob in exc.problems:
                    problems.append(
                        Problem(prob.key, prob.value, f"{prob.allowed} (member {tag})")
                    )
                continue
            name = _member_name(overrides, r)
            if name in seen:
                name = f"{name}_{len(members)}"
            seen.add(name)
            members.append(SweepMember(name, overrides, r, cfg))
    if problems:
        # one line per distinct problem
        uniq = list({str(q): q for q in problems}.values())
        raise ConfigProblems(uniq, str(p))
    return {"mode": mode, "replicas": replicas, "axes": axes}, members


def dumps_toml(cfg: ExperimentConfig) -> str:
    """The resolved config as TOML text (tomli-w), or JSON if it is absent."""
    data = cfg.resolved_dict()
    try:
        import tomli_w
    except ImportError:  # pragma: no cover - tomli-w is a dependency
        return json.dumps(data, indent=2)
    return tomli_w.dumps(data)

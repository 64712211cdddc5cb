"""Input problems: one :class:`Problem` per bad key, collected, never raised
one at a time; :class:`ConfigProblems` holds them (the CLI prints one per line
and exits with code 2)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError


@dataclass(frozen=True)
class Problem:
    """One bad key: its dotted path, the value found and what is allowed."""

    key: str
    value: Any
    allowed: str

    def __str__(self) -> str:
        if self.value is _MISSING:
            return f"{self.key}: missing; {self.allowed}"
        return f"{self.key} = {_short(self.value)}: {self.allowed}"


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


class ConfigProblems(Exception):
    """An experiment file has problems (one line each when printed)."""

    def __init__(self, problems: list[Problem], source: str = "") -> None:
        self.problems = problems
        self.source = source
        super().__init__("\n".join(str(p) for p in problems))

    def lines(self) -> list[str]:
        """One line per problem, prefixed with the file name."""
        pre = f"{self.source}: " if self.source else ""
        return [f"{pre}{p}" for p in self.problems]


def _short(v: Any) -> str:
    s = json.dumps(v) if isinstance(v, str | int | float | bool | list) else repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _loc_to_key(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _model_at(loc: tuple) -> type[BaseModel] | None:
    import typing

    from .schema import ExperimentConfig

    model: type[BaseModel] = ExperimentConfig
    for part in loc[:-1]:
        fld = model.model_fields.get(str(part))
        ann = getattr(fld, "annotation", None) if fld else None
        if not isinstance(ann, type):  # an optional table: ``Model | None``
            ann = next((a for a in typing.get_args(ann) if isinstance(a, type)), None)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
        else:
            return None
    return model


def problems_from_validation(err: ValidationError) -> list[Problem]:
    """Turn pydantic errors into one Problem per key path."""
    out: dict[str, Problem] = {}
    for e in err.errors(include_url=False):
        loc = tuple(e["loc"])
        # union members add their type to the location: keep the field path
        while (
            loc
            and isinstance(loc[-1], str)
            and ("[" in loc[-1] or loc[-1] in ("float", "int", "str", "list", "none"))
        ):
            loc = loc[:-1]
        key = _loc_to_key(loc)
        if key in out:
            continue
        kind = e["type"]
        if kind == "extra_forbidden":
            model = _model_at(loc)
            allowed = sorted(model.model_fields) if model else []
            out[key] = Problem(
                key, e.get("input"), "unknown key; allowed here: " + ", ".join(allowed)
            )
        elif kind == "missing":
            out[key] = Problem(key, _MISSING, "required")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            out[key] = Problem(key, e.get("input"), msg)
    return list(out.values())

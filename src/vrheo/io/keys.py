"""Every experiment-file key, from the schema itself (``vrheo keys``).

The reference of the experiment file is generated from the pydantic models of
``vrheo.io.schema`` (their field types, defaults, bounds and descriptions),
so it cannot drift from what the loader accepts.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from .schema import ExperimentConfig


@dataclass(frozen=True)
class KeyRow:
    """One key of the experiment file.

    Attributes:
        key: dotted path, ``[]`` marking a table that may repeat
            (``geometry.walls[].kind``).
        type: the accepted type, ``a | b`` or the allowed literal values.
        default: the default as written in TOML, ``required`` or ``(table)``.
        bounds: numeric bounds (``> 0``, ``>= 1`` ...), empty when none.
        description: the schema's description of the key.
    """

    key: str
    type: str
    default: str
    bounds: str
    description: str


def _args(tp: object) -> tuple[object, ...]:
    return typing.get_args(tp)


def _is_union(tp: object) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType)


def _model_of(tp: object) -> tuple[type[BaseModel] | None, bool]:
    """The model inside ``tp`` (through Optional and list), and whether it repeats."""
    if _is_union(tp):
        for a in _args(tp):
            m, rep = _model_of(a)
            if m is not None:
                return m, rep
        return None, False
    if typing.get_origin(tp) in (list, tuple):
        for a in _args(tp):
            m, _ = _model_of(a)
            if m is not None:
                return m, True
        return None, False
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return tp, False
    return None, False


def _type_name(tp: object) -> str:
    if tp is type(None):
        return "none"
    if typing.get_origin(tp) is typing.Literal:
        return " / ".join(repr(a).replace("'", '"') for a in _args(tp))
    if _is_union(tp):
        return " | ".join(_type_name(a) for a in _args(tp))
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        inner = ", ".join(_type_name(a) for a in _args(tp) if a is not Ellipsis)
        return f"list of {inner}" if inner else "list"
    if origin is dict:
        return "table"
    names = {float: "number", int: "integer", str: "string", bool: "boolean"}
    if isinstance(tp, type):
        return names.get(tp, tp.__name__)
    return str(tp).replace("typing.", "")


def _default(info: FieldInfo) -> str:
    if info.default is PydanticUndefined:
        return "(table)" if info.default_factory is not None else "required"
    d = info.default
    if d is None:
        return "unset"
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, str):
        return f'"{d}"'
    return repr(d)


def _bounds(info: FieldInfo) -> str:
    out = []
    for m in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            v = getattr(m, attr, None)
            if v is not None:
                out.append(
                    f"{sym} {v:g}" if isinstance(v, int | float) else f"{sym} {v}"
                )
    return ", ".join(out)


def schema_keys(
    model: type[BaseModel] = ExperimentConfig, prefix: str = ""
) -> list[KeyRow]:
    """Every key of ``model`` and of its sub-tables, depth first, in file order."""
    rows: list[KeyRow] = []
    for name, info in model.model_fields.items():
        key = prefix + (info.alias or name)
        sub, repeats = _model_of(info.annotation)
        desc = " ".join((info.description or "").split())
        if sub is not None:
            table = key + ("[]" if repeats else "")
            rows.append(KeyRow(table, "table", _default(info), "", desc))
            rows.extend(schema_keys(sub, table + "."))
        else:
            rows.append(
                KeyRow(key, _type_name(info.annotation), _default(info),
                       _bounds(info), desc)
            )  # fmt: skip
    return rows


def keys_markdown(rows: list[KeyRow] | None = None) -> str:
    """The keys as a markdown table (the experiment-file reference)."""
    rows = schema_keys() if rows is None else rows
    out = ["| key | type | default | bounds | description |", "|---|---|---|---|---|"]
    for r in rows:
        cells = [f"`{r.key}`", r.type, r.default, r.bounds, r.description]
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(out)


def keys_text(rows: list[KeyRow] | None = None) -> str:
    """The keys as plain text, one key per line with its description."""
    rows = schema_keys() if rows is None else rows
    out = []
    for r in rows:
        extra = ", ".join(x for x in (r.type, f"default {r.default}", r.bounds) if x)
        out.append(f"{r.key}  ({extra})\n    {r.description}")
    return "\n".join(out)

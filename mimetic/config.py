"""Schema-checked YAML -> frozen dataclasses (shared by controller configs and scenarios).

A schema is a frozen dataclass. Each field's type and ``metadata`` (made with :func:`spec`)
say what the YAML may contain:

- ``float`` / ``int`` / ``bool`` / ``str`` scalars, with ``lo``/``hi`` range (inclusive) and
  ``choices`` for strings;
- ``tuple[float, ...]`` vectors with ``length``;
- :class:`JointValues`: a per-joint mapping ``{joint_name: value}`` with an optional ``default``
  key (joints not listed take it; without ``default`` every joint must be listed), stored as a
  tuple in ``JOINT_NAMES`` order;
- nested dataclasses (YAML mappings) and ``tuple[Dataclass, ...]`` (YAML lists of mappings);
- ``X | None`` for optional values.

Unknown keys, missing keys (fields without a default), wrong types and out-of-range values raise
:class:`mimetic.errors.ConfigError` naming the file, the key path (``tasks.posture.weight``),
the line (from ``yaml.compose`` marks) and what was expected. The file itself is parsed with
``yaml.safe_load`` semantics (the composed node tree is constructed with ``SafeLoader``).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from mimetic.errors import ConfigError

T = TypeVar("T")

#: Robot joint order (kept in sync with ``mimetic_robot.model.JOINT_NAMES``, see INTERFACES.md).
JOINT_NAMES: tuple[str, ...] = (
    "l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll",
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
)


class JointValues(tuple):
    """Per-joint float values in ``JOINT_NAMES`` order (immutable tuple subclass)."""

    def as_dict(self) -> dict[str, float]:
        """Return ``{joint_name: value}``."""
        return dict(zip(JOINT_NAMES, self, strict=True))


def spec(
    *,
    lo: float | None = None,
    hi: float | None = None,
    choices: Sequence[str] | None = None,
    length: int | None = None,
    unit: str = "",
    doc: str = "",
) -> dict[str, Any]:
    """Field metadata for the validator (``dataclasses.field(metadata=spec(...))``)."""
    return {"lo": lo, "hi": hi, "choices": tuple(choices) if choices else None,
            "length": length, "unit": unit, "doc": doc}


def field(default: Any = dataclasses.MISSING, **kw: Any) -> Any:
    """Shorthand for ``dataclasses.field(default=..., metadata=spec(**kw))``."""
    return dataclasses.field(default=default, metadata=spec(**kw))


# -- line numbers ------------------------------------------------------------------------------

def _line_map(node: yaml.Node | None, prefix: str = "", out: dict[str, int] | None = None
              ) -> dict[str, int]:
    """Map key paths (``a.b[2].c``) to 1-based line numbers of their values."""
    out = {} if out is None else out
    if node is None:
        return out
    if prefix not in out:
        out[prefix] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = str(k.value)
            path = f"{prefix}.{key}" if prefix else key
            out[path] = k.start_mark.line + 1
            _line_map(v, path, out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            path = f"{prefix}[{i}]"
            out[path] = v.start_mark.line + 1
            _line_map(v, path, out)
    return out


class _Ctx:
    def __init__(self, path: str | None, lines: Mapping[str, int]) -> None:
        self.path = path
        self.lines = lines

    def error(self, key: str, message: str) -> ConfigError:
        line = self.lines.get(key)
        if line is None:  # fall back to the closest parent that has a line
            parent = key
            while parent and line is None:
                parent = parent.rsplit(".", 1)[0] if "." in parent else ""
                line = self.lines.get(parent)
        return ConfigError(message, path=self.path, line=line, field=key or "<root>")


def _describe(meta: Mapping[str, Any], kind: str) -> str:
    lo, hi, unit = meta.get("lo"), meta.get("hi"), meta.get("unit") or ""
    unit_s = f" [{unit}]" if unit else ""
    if lo is not None and hi is not None:
        return f"{kind} in [{lo}, {hi}]{unit_s}"
    if lo is not None:
        return f"{kind} >= {lo}{unit_s}"
    if hi is not None:
        return f"{kind} <= {hi}{unit_s}"
    return kind + unit_s


def _check_range(x: float, meta: Mapping[str, Any], key: str, ctx: _Ctx, kind: str) -> None:
    lo, hi = meta.get("lo"), meta.get("hi")
    if (lo is not None and x < lo) or (hi is not None and x > hi) or (
        isinstance(x, float) and not math.isfinite(x)
    ):
        raise ctx.error(key, f"value {x!r} out of range: expected {_describe(meta, kind)}")


def _to_float(v: Any, meta: Mapping[str, Any], key: str, ctx: _Ctx) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ctx.error(key, f"expected a number ({_describe(meta, 'float')}), got "
                             f"{type(v).__name__} {v!r}")
    x = float(v)
    _check_range(x, meta, key, ctx, "float")
    return x


def _convert(tp: Any, v: Any, meta: Mapping[str, Any], key: str, ctx: _Ctx) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None:
            return None
        return _convert(args[0], v, meta, key, ctx)
    if dataclasses.is_dataclass(tp):
        return _build(tp, v, key, ctx)
    if tp is JointValues:
        return _joint_values(v, meta, key, ctx)
    if tp is float:
        return _to_float(v, meta, key, ctx)
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ctx.error(key, f"expected an integer ({_describe(meta, 'int')}), got "
                                 f"{type(v).__name__} {v!r}")
        _check_range(v, meta, key, ctx, "int")
        return int(v)
    if tp is bool:
        if not isinstance(v, bool):
            raise ctx.error(key, f"expected true/false, got {type(v).__name__} {v!r}")
        return v
    if tp is str:
        if not isinstance(v, str):
            raise ctx.error(key, f"expected a string, got {type(v).__name__} {v!r}")
        choices = meta.get("choices")
        if choices and v not in choices:
            raise ctx.error(key, f"unknown value {v!r}: expected one of {', '.join(choices)}")
        return v
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(v, list | tuple):
            raise ctx.error(key, f"expected a list, got {type(v).__name__} {v!r}")
        n = meta.get("length")
        if n is not None and len(v) != n:
            raise ctx.error(key, f"expected a list of {n} values, got {len(v)}")
        item_tp = args[0]
        item_meta = meta if not dataclasses.is_dataclass(item_tp) else {}
        return tuple(_convert(item_tp, x, item_meta, f"{key}[{i}]", ctx)
                     for i, x in enumerate(v))
    if tp is Any:
        return v
    raise TypeError(f"validator does not support type {tp!r} (field {key})")  # schema bug


def _joint_values(v: Any, meta: Mapping[str, Any], key: str, ctx: _Ctx) -> JointValues:
    if isinstance(v, int | float) and not isinstance(v, bool):
        x = _to_float(v, meta, key, ctx)
        return JointValues([x] * len(JOINT_NAMES))
    if not isinstance(v, dict):
        raise ctx.error(key, "expected a mapping {joint_name: value} (optionally with "
                             f"'default'), got {type(v).__name__} {v!r}")
    default = None
    if "default" in v:
        default = _to_float(v["default"], meta, f"{key}.default", ctx)
    vals: list[float] = []
    for name in v:
        if name != "default" and name not in JOINT_NAMES:
            raise ctx.error(f"{key}.{name}", f"unknown joint name {name!r}; valid joint "
                                             f"names: {', '.join(JOINT_NAMES)} (or 'default')")
    for name in JOINT_NAMES:
        if name in v:
            vals.append(_to_float(v[name], meta, f"{key}.{name}", ctx))
        elif default is not None:
            vals.append(default)
        else:
            raise ctx.error(key, f"missing joint {name!r} (list every joint or give 'default')")
    return JointValues(vals)


def _build(cls: type[T], data: Any, prefix: str, ctx: _Ctx) -> T:
    if not isinstance(data, dict):
        raise ctx.error(prefix, f"expected a mapping with keys "
                                f"{', '.join(f.name for f in dataclasses.fields(cls))}, "
                                f"got {type(data).__name__} {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k in data:
        if k not in fields:
            path = f"{prefix}.{k}" if prefix else str(k)
            raise ctx.error(path, f"unknown key {k!r}; valid keys here: "
                                  f"{', '.join(fields)}")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        path = f"{prefix}.{name}" if prefix else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ctx.error(prefix, f"missing key {path!r} (expected "
                                        f"{_describe(f.metadata, _kind(hints[name]))})")
            continue
        kwargs[name] = _convert(hints[name], data[name], f.metadata, path, ctx)
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if callable(check):
        problem = check()
        if problem:
            bad_key, msg = problem
            raise ctx.error(f"{prefix}.{bad_key}" if prefix else bad_key, msg)
    return obj


def _kind(tp: Any) -> str:
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return getattr(tp, "__name__", str(tp))


def parse(cls: type[T], text: str, *, path: str | Path | None = None) -> T:
    """Parse YAML ``text`` into the frozen dataclass ``cls`` (see module doc).

    Raises:
        ConfigError: garbled YAML, unknown/missing key, wrong type, out-of-range value.
    """
    src = None if path is None else str(path)
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = None if mark is None else mark.line + 1
        raise ConfigError(f"invalid YAML: {exc}", path=src, line=line) from None
    except (ValueError, TypeError, RecursionError) as exc:  # e.g. odd scalars
        raise ConfigError(f"invalid YAML: {exc}", path=src) from None
    ctx = _Ctx(src, _line_map(node))
    if data is None:
        data = {}
    return _build(cls, data, "", ctx)


def load(cls: type[T], path: str | Path) -> T:
    """Read and :func:`parse` a YAML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config file: {exc}", path=p) from None
    return parse(cls, text, path=p)


def to_dict(obj: Any) -> Any:
    """Dataclass tree -> plain python (for JSON / YAML dumps of the resolved config)."""
    if isinstance(obj, JointValues):
        return obj.as_dict()
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_dict(x) for x in obj]
    return obj

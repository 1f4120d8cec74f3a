"""One configuration mechanism: typed, frozen, checked config objects, from YAML or from Python.

Every config object of the project (controller, scenario, demo, imitation, and the interaction
configs to come) is a frozen dataclass deriving from :class:`Config`. Each field's type and
``metadata`` (made with :func:`field` / :func:`spec`) say what it may hold:

- ``float`` / ``int`` / ``bool`` / ``str`` scalars, with ``lo``/``hi`` range (inclusive),
  ``gt`` (exclusive lower bound) and ``choices`` for strings;
- ``tuple[float, ...]`` vectors with ``length`` (``tuple[float, float]`` implies length 2);
- a :class:`JointValues` subclass that carries its joint names (``names``): a per-joint mapping
  ``{joint_name: value}`` with an optional ``default`` key (joints not listed take it; without
  ``default`` every joint must be listed), stored as a tuple in ``names`` order;
- nested dataclasses (YAML mappings) and ``tuple[Dataclass, ...]`` (YAML lists of mappings);
- ``X | None`` for optional values;
- an optional ``validate() -> (field, message) | None`` for checks across fields.

The same checks run twice over, in the same code: :func:`parse` / :func:`load` (YAML text)
and construction in Python (``DemoConfig(seed=3)``: :meth:`Config.__post_init__`). Unknown,
duplicate and missing keys, wrong types and out-of-range values raise
:class:`mimetic.errors.ConfigError` naming the file, the line and the key path
(``tasks.posture.weight``) and what was expected; in Python, the class and the field. A field
shared by several config classes is defined once and reused with :func:`field_like`.

Why this validator and not pydantic v2: the line numbers come from the YAML node tree
(``yaml.compose`` marks, which is also where duplicate keys are seen -- ``yaml.safe_load``
silently keeps the last one); pydantic knows nothing of YAML and would need this same line
mapping on top of its own error paths. It is no new dependency (PyYAML is needed anyway), and
the result is plain frozen dataclasses whose attribute reads cost nothing in the controller's
hot loop. Construction checks cost ~10-100 us per object; configs are built once per run.

The file itself is parsed with ``yaml.safe_load`` semantics by the bounded loader of
:mod:`mimetic.config_yaml` (at most 1 MiB, aliases expanding to at most 100 000 nodes, no
recursive alias, no duplicate key, a regular file); :func:`load_yaml` reads schema-free YAML
through the same loader. :func:`check_option` checks a command-line value against a field, so
an option and its YAML key have one range and one message.
"""

from __future__ import annotations

import contextvars
import dataclasses
import functools
import math
import numbers
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from mimetic.config_yaml import compose_yaml, read_yaml_file, short_repr
from mimetic.errors import ConfigError

T = TypeVar("T")

#: set while :func:`parse` builds objects from already checked YAML values
_FROM_YAML: contextvars.ContextVar[bool] = contextvars.ContextVar("_FROM_YAML", default=False)


class JointValues(tuple):
    """Per-joint float values in ``names`` order (immutable tuple subclass).

    Subclass it with the joint names as a class attribute (``names = JOINT_NAMES``); the
    validator reads the names from the field's type, so this module holds no joint list.
    """

    names: ClassVar[tuple[str, ...]] = ()

    def as_dict(self) -> dict[str, float]:
        """Return ``{joint_name: value}``."""
        return dict(zip(self.names, self, strict=True))


class Config:
    """Base of every config dataclass: the field checks run when an object is built.

    ``@dataclass(frozen=True) class X(Config): ...``. Building ``X(...)`` in Python runs the
    checks of :func:`parse` (type, range, choices, length, joint names, nested configs, then
    ``validate()``) and raises :class:`~mimetic.errors.ConfigError` naming the class and the
    field; numbers are stored as ``float`` / ``int`` and sequences as tuples, as from YAML.
    Objects built by :func:`parse` are not checked twice.
    """

    def __post_init__(self) -> None:
        if not _FROM_YAML.get():
            check(self)


def spec(
    *,
    lo: float | None = None,
    hi: float | None = None,
    gt: float | None = None,
    choices: Sequence[str] | None = None,
    length: int | None = None,
    unit: str = "",
    doc: str = "",
) -> dict[str, Any]:
    """Field metadata (``dataclasses.field(metadata=spec(...))``); bounds are in ``unit``."""
    return {"lo": lo, "hi": hi, "gt": gt, "choices": tuple(choices) if choices else None,
            "length": length, "unit": unit, "doc": doc}


def field(default: Any = dataclasses.MISSING, **kw: Any) -> Any:
    """Shorthand for ``dataclasses.field(default=..., metadata=spec(**kw))``."""
    return dataclasses.field(default=default, metadata=spec(**kw))


def field_like(cls: type, name: str, *, default: Any = dataclasses.MISSING) -> Any:
    """Field ``name`` of config class ``cls`` again (same checks; shared fields are defined
    once, in ``cls``), optionally with another default."""
    f = {x.name: x for x in dataclasses.fields(cls)}[name]
    value = f.default if default is dataclasses.MISSING else default
    return dataclasses.field(default=value, metadata=f.metadata)


class _Ctx:
    """Where errors point: the file and its line map (YAML), or the class (Python)."""

    def __init__(self, path: str | None, lines: Mapping[str, int], owner: str = "") -> None:
        self.path = path
        self.lines = lines
        self.owner = owner

    def error(self, key: str, message: str) -> ConfigError:
        line = self.lines.get(key)
        if line is None:  # fall back to the closest parent that has a line
            parent = key
            while parent and line is None:
                parent = parent.rsplit(".", 1)[0] if "." in parent else ""
                line = self.lines.get(parent)
        if self.owner:
            message = f"{self.owner}: {message}"
        return ConfigError(message, path=self.path, line=line, field=key or "<root>")


# -- value checks -------------------------------------------------------------------------------

def _describe(meta: Mapping[str, Any], kind: str) -> str:
    lo, hi, gt, unit = meta.get("lo"), meta.get("hi"), meta.get("gt"), meta.get("unit") or ""
    unit_s = f" [{unit}]" if unit else ""
    low = f"[{lo}" if lo is not None else (f"({gt}" if gt is not None else None)
    if low is not None and hi is not None:
        return f"{kind} in {low}, {hi}]{unit_s}"
    if lo is not None:
        return f"{kind} >= {lo}{unit_s}"
    if gt is not None:
        return f"{kind} > {gt}{unit_s}"
    if hi is not None:
        return f"{kind} <= {hi}{unit_s}"
    return kind + unit_s


def _check_range(x: float, meta: Mapping[str, Any], key: str, ctx: _Ctx, kind: str) -> None:
    lo, hi, gt = meta.get("lo"), meta.get("hi"), meta.get("gt")
    if (lo is not None and x < lo) or (hi is not None and x > hi) or (
        gt is not None and not x > gt) or (isinstance(x, float) and not math.isfinite(x)):
        raise ctx.error(key, f"value {x!r} out of range: expected {_describe(meta, kind)}")


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _to_float(v: Any, meta: Mapping[str, Any], key: str, ctx: _Ctx) -> float:
    if not _is_number(v):
        raise ctx.error(key, f"expected a number ({_describe(meta, 'float')}), got "
                             f"{type(v).__name__} {short_repr(v)}")
    try:
        x = float(v)
    except OverflowError:  # an integer too large for a float
        raise ctx.error(key, f"value out of range: expected {_describe(meta, 'float')}"
                        ) from None
    _check_range(x, meta, key, ctx, "float")
    return x


def _convert(tp: Any, v: Any, meta: Mapping[str, Any], key: str, ctx: _Ctx) -> Any:
    """Check ``v`` against type ``tp`` and ``meta``; return it as stored (float, tuple...)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None:
            return None
        return _convert(args[0], v, meta, key, ctx)
    if dataclasses.is_dataclass(tp):
        if isinstance(v, tp):  # built in Python: checked by its own construction
            return v
        if ctx.owner:
            raise ctx.error(key, f"expected a {tp.__name__}, got {type(v).__name__} "
                                 f"{short_repr(v)}")
        return _build(tp, v, key, ctx)
    if isinstance(tp, type) and issubclass(tp, JointValues):
        return _joint_values(tp, v, meta, key, ctx)
    if tp is float:
        return _to_float(v, meta, key, ctx)
    if tp is int:
        if not (isinstance(v, numbers.Integral) and not isinstance(v, bool)):
            raise ctx.error(key, f"expected an integer ({_describe(meta, 'int')}), got "
                                 f"{type(v).__name__} {short_repr(v)}")
        _check_range(v, meta, key, ctx, "int")
        return int(v)
    if tp is bool:
        if not isinstance(v, bool):
            raise ctx.error(key, f"expected true/false, got {type(v).__name__} {short_repr(v)}")
        return v
    if tp is str:
        if not isinstance(v, str):
            raise ctx.error(key, f"expected a string, got {type(v).__name__} {short_repr(v)}")
        choices = meta.get("choices")
        if choices and v not in choices:
            raise ctx.error(key, f"unknown value {short_repr(v)}: expected one of "
                                 f"{', '.join(choices)}")
        return v
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(v, list | tuple):
            raise ctx.error(key, f"expected a list, got {type(v).__name__} {short_repr(v)}")
        n = meta.get("length")
        if n is None and args and args[-1] is not Ellipsis:
            n = len(args)
        if n is not None and len(v) != n:
            raise ctx.error(key, f"expected a list of {n} values, got {len(v)}")
        item_tp = args[0]
        item_meta = meta if not dataclasses.is_dataclass(item_tp) else {}
        return tuple(_convert(item_tp, x, item_meta, f"{key}[{i}]", ctx)
                     for i, x in enumerate(v))
    if tp is Any:
        return v
    raise TypeError(f"validator does not support type {tp!r} (field {key})")  # schema bug


def _joint_values(tp: type[JointValues], v: Any, meta: Mapping[str, Any], key: str,
                  ctx: _Ctx) -> JointValues:
    names = tp.names
    if not names:
        raise TypeError(f"{tp.__name__} has no joint names (field {key})")  # schema bug
    if _is_number(v):
        x = _to_float(v, meta, key, ctx)
        return tp([x] * len(names))
    if ctx.owner and isinstance(v, list | tuple):  # Python: values in ``names`` order
        if len(v) != len(names):
            raise ctx.error(key, f"expected {len(names)} values ({', '.join(names)}), "
                                 f"got {len(v)}")
        return tp(_to_float(x, meta, f"{key}.{n}", ctx) for n, x in zip(names, v, strict=True))
    if not isinstance(v, dict):
        raise ctx.error(key, "expected a mapping {joint_name: value} (optionally with "
                             f"'default'), got {type(v).__name__} {short_repr(v)}")
    default = None
    if "default" in v:
        default = _to_float(v["default"], meta, f"{key}.default", ctx)
    vals: list[float] = []
    for name in v:
        if name != "default" and name not in names:
            raise ctx.error(f"{key}.{name}", f"unknown joint name {short_repr(name)}; valid joint "
                                             f"names: {', '.join(names)} (or 'default')")
    for name in names:
        if name in v:
            vals.append(_to_float(v[name], meta, f"{key}.{name}", ctx))
        elif default is not None:
            vals.append(default)
        else:
            raise ctx.error(key, f"missing joint {name!r} (list every joint or give 'default')")
    return tp(vals)


@functools.cache
def _schema(cls: type) -> tuple[tuple[dataclasses.Field, Any], ...]:
    """(field, resolved type) of every field of a config class (cached: classes are fixed)."""
    hints = typing.get_type_hints(cls)
    return tuple((f, hints[f.name]) for f in dataclasses.fields(cls))


def _validate(obj: Any, prefix: str, ctx: _Ctx) -> None:
    check_fn = getattr(obj, "validate", None)
    if callable(check_fn):
        problem = check_fn()
        if problem:
            bad_key, msg = problem
            raise ctx.error(f"{prefix}.{bad_key}" if prefix else bad_key, msg)


def _build(cls: type[T], data: Any, prefix: str, ctx: _Ctx) -> T:
    if not isinstance(data, dict):
        raise ctx.error(prefix, f"expected a mapping with keys "
                                f"{', '.join(f.name for f in dataclasses.fields(cls))}, "
                                f"got {type(data).__name__} {short_repr(data)}")
    fields = {f.name: (f, tp) for f, tp in _schema(cls)}
    for k in data:
        if k not in fields:
            path = f"{prefix}.{k}" if prefix else str(k)
            raise ctx.error(path, f"unknown key {short_repr(k)}; valid keys here: "
                                  f"{', '.join(fields)}")
    kwargs: dict[str, Any] = {}
    for name, (f, tp) in fields.items():
        path = f"{prefix}.{name}" if prefix else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ctx.error(prefix, f"missing key {path!r} (expected "
                                        f"{_describe(f.metadata, _kind(tp))})")
            continue
        kwargs[name] = _convert(tp, data[name], f.metadata, path, ctx)
    token = _FROM_YAML.set(True)
    try:
        obj = cls(**kwargs)
    finally:
        _FROM_YAML.reset(token)
    _validate(obj, prefix, ctx)
    return obj


def _kind(tp: Any) -> str:
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return getattr(tp, "__name__", str(tp))


def check(obj: Any) -> None:
    """Run the field checks and ``validate()`` on a config object built in Python.

    Stores each value as :func:`parse` would (``int`` -> ``float`` for float fields, lists ->
    tuples, per-joint values -> the field's :class:`JointValues` type).

    Raises:
        ConfigError: naming the class and the field.
    """
    ctx = _Ctx(None, {}, owner=type(obj).__name__)
    for f, tp in _schema(type(obj)):
        v = getattr(obj, f.name)
        new = _convert(tp, v, f.metadata, f.name, ctx)
        if new is not v:
            object.__setattr__(obj, f.name, new)
    _validate(obj, "", ctx)


def parse(cls: type[T], text: str, *, path: str | Path | None = None) -> T:
    """Parse YAML ``text`` into the frozen dataclass ``cls`` (see module doc).

    Raises:
        ConfigError: garbled or empty YAML, unknown/duplicate/missing key, wrong type,
            out-of-range value, and what :func:`mimetic.config_yaml.compose_yaml` refuses
            (more than 1 MiB, aliases expanding beyond 100 000 nodes, recursive aliases).
    """
    src = None if path is None else str(path)
    node, data, lines = compose_yaml(text, src)
    if data is None:
        what = "empty file" if src else "empty YAML text"
        if node is not None and node.value != "":
            what = f"the {'file' if src else 'YAML text'} holds only null"
        keys = ", ".join(f.name for f in dataclasses.fields(cls))
        raise ConfigError(f"{what}: expected a mapping with keys {keys}", path=src,
                          field="<root>", line=1 if node is None else node.start_mark.line + 1)
    return _build(cls, data, "", _Ctx(src, lines))


def load(cls: type[T], path: str | Path) -> T:
    """Read (:func:`mimetic.config_yaml.read_yaml_file`: a regular file of at most 1 MiB) and
    :func:`parse` a YAML file."""
    return parse(cls, read_yaml_file(path), path=Path(path))


def load_yaml(path: str | Path, *, allow_empty: bool = False) -> Any:
    """Plain data of a free-form YAML file (no schema: sweeps, label maps), with every check of
    :func:`load` (size, aliases, duplicate keys; line numbers in the errors).

    Raises:
        ConfigError: as :func:`load`; an empty file unless ``allow_empty`` (then ``None``).
    """
    p = Path(path)
    node, data, _ = compose_yaml(read_yaml_file(p), p)
    if node is None and not allow_empty:
        raise ConfigError("empty file: expected YAML content", path=p, line=1, field="<root>")
    return data


def check_option(value: Any, cls: type, name: str, option: str) -> Any:
    """Check a command-line value against the field ``name`` of config class ``cls`` (same
    type, range and message as in YAML, so the two cannot drift); returns it as stored.

    Raises:
        ConfigError: ``"option --duration: value -3.0 out of range: expected float in
            [0.01, 36000.0] [s]"`` (``field`` is the option).
    """
    f, tp = next((f, tp) for f, tp in _schema(cls) if f.name == name)
    return check_value(value, tp, f.metadata, option)


def check_value(value: Any, tp: Any, meta: Mapping[str, Any], option: str) -> Any:
    """:func:`check_option` for a type and :func:`spec` metadata given directly."""
    ctx = _Ctx(None, {}, owner=f"option {option}")
    try:
        return _convert(tp, value, meta, option, ctx)
    except ConfigError as exc:
        raise ConfigError(exc.detail, field=None) from None


def to_dict(obj: Any) -> Any:
    """Dataclass tree -> plain python (for JSON / YAML dumps of the resolved config)."""
    if isinstance(obj, JointValues):
        return obj.as_dict()
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_dict(x) for x in obj]
    return obj

"""Declared YAML schemas and the one validator derived from them.

A schema is a frozen dataclass declared with ``@schema``, whose fields say where their value lives in a YAML mapping, in
which unit, and within which bounds:

- ``key("radius_km", "km", gt=0)`` reads ``radius_km``, checks the bound in the file's unit (km)
  and stores SI (m); a dotted key (``"initial.u"``) reads a nested mapping;
- ``section("stage1")`` validates a nested mapping against the field's own schema class;
- ``entry_key()`` takes the key under which a record sits in a mapping of records;
- ``yaml_file("mars.yaml")`` makes a field of the top-level record a whole file.

The annotation gives the type: ``float``, ``int``, ``bool`` and ``str`` (a bool is not a number,
an integral float is not an int), ``tuple[float, ...]`` or ``np.ndarray`` (a list of numbers,
``length`` long), a schema class (a section), ``Mapping[int, Schema]`` (records under integer
keys), or ``X | None`` (YAML ``null`` gives None). :func:`validate_mapping` walks a declaration and
a mapping together; a key that no field declares is refused, and every failure is one
:class:`InputError` line naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import MISSING, dataclass
from typing import Any, TypeVar, dataclass_transform

import numpy as np

from ..errors import InputError

KM = 1000.0
DEG = math.pi / 180.0

# The units a file may write, and the factor that takes each to SI. SI units are listed too (factor
# 1), so every dimensional field names its unit in the declaration.
UNITS: dict[str, float] = {
    "km": KM,
    "km^3/s^2": KM**3,
    "deg": DEG,
    "m": 1.0,
    "s": 1.0,
    "kg": 1.0,
    "N": 1.0,
    "m/s": 1.0,
    "m/s^2": 1.0,
    "kg/m^3": 1.0,
    "m^2": 1.0,
    "rad/s": 1.0,
    "1/rad": 1.0,
    "deg/s": DEG,
}


@dataclass(frozen=True)
class Spec:
    """Where a field's value lives and what it may be; bounds are in the file's unit."""

    path: tuple[str, ...] = ()  # () for an entry key
    unit: str | None = None
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    plus: str | None = None  # a dotted name of the context, added after the conversion to SI
    entry_key: bool = False


T = TypeVar("T")


def key(
    name: str,
    unit: str | None = None,
    *,
    default: Any = MISSING,
    compare: bool = True,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    plus: str | None = None,
) -> Any:
    """A field read from ``name`` (dotted for a nested mapping), in ``unit`` (a key of UNITS).

    ``plus`` names a value of the context (``"mars.radius"``) added to the SI value; ``default``
    makes the key optional; ``compare`` is the dataclass's.
    """
    if unit is not None and unit not in UNITS:
        raise ValueError(f"unknown unit {unit!r} for {name!r}")
    spec = Spec(tuple(name.split(".")), unit, gt, ge, lt, le, choices, length, plus)
    return dataclasses.field(default=default, compare=compare, metadata={"config": spec})


def section(name: str, *, compare: bool = True) -> Any:
    """A nested mapping ``name`` validated against the field's schema class (or records under integer keys)."""
    return dataclasses.field(compare=compare, metadata={"config": Spec(tuple(name.split(".")))})


def yaml_file(name: str, *, compare: bool = True) -> Any:
    """A field of the top-level record: the whole file ``name``, validated against the field's type."""
    return dataclasses.field(compare=compare, metadata={"file": name})


def entry_key() -> Any:
    """The integer key under which this record sits in its mapping of records."""
    return dataclasses.field(metadata={"config": Spec(entry_key=True)})


@dataclass_transform(frozen_default=True, field_specifiers=(key, section, entry_key, yaml_file))
def schema(cls: type[T]) -> type[T]:
    """Declare ``cls`` a schema: a frozen dataclass whose fields are :func:`key`, :func:`section`,
    :func:`entry_key` or :func:`yaml_file` (type checkers then know which fields are required)."""
    return dataclass(frozen=True)(cls)


def validate_mapping(schema_cls: Any, mapping: Any, file_label: str, context: Mapping[str, Any] | None = None) -> Any:
    """An instance of the frozen dataclass ``schema_cls`` built from ``mapping`` (parsed YAML), or,
    for ``schema_cls = Mapping[int, Record]``, a dict of Records under the file's integer keys.

    Every field of a schema class must be declared with :func:`key`, :func:`section` or
    :func:`entry_key`. Values are type-checked (a bool is not a number), bound-checked in the
    file's unit, converted to SI and shifted by their ``plus`` entry of ``context`` (an object or a
    mapping reached by dotted names). Keys no field declares are refused. Every failure is an
    :class:`InputError` whose one line names ``file_label`` and the dotted key.
    """
    where = _Where(file_label, ())
    if typing.get_origin(schema_cls) is Mapping:
        return _records(typing.get_args(schema_cls)[1], mapping, where, context or {})
    return _build(schema_cls, mapping, where, context or {}, None)


@dataclass(frozen=True)
class _Where:
    label: str
    prefix: tuple[str, ...]

    def name(self, path: tuple[str, ...]) -> str:
        return ".".join(self.prefix + path)

    def error(self, path: tuple[str, ...], what: str) -> InputError:
        return InputError(f"{self.label}: '{self.name(path)}' {what}")


@functools.cache
def _declared(schema_cls: type) -> tuple[tuple[dataclasses.Field, Spec, Any], ...]:
    hints = typing.get_type_hints(schema_cls)
    out = []
    for f in dataclasses.fields(schema_cls):
        spec = f.metadata.get("config")
        if spec is None:
            raise TypeError(f"{schema_cls.__name__}.{f.name} is not declared with key(), section() or entry_key()")
        out.append((f, spec, hints[f.name]))
    return tuple(out)


def _require_mapping(raw: Any, where: _Where) -> None:
    if not isinstance(raw, Mapping):
        raise where.error((), "must be a mapping") if where.prefix else InputError(f"{where.label} must hold a mapping")


def _build(schema_cls: type, mapping: Any, where: _Where, context: Mapping[str, Any], entry: int | None) -> Any:
    _require_mapping(mapping, where)
    declared = _declared(schema_cls)
    _refuse_unknown(mapping, _key_tree([s.path for _, s, _ in declared if not s.entry_key]), where, ())
    values: dict[str, Any] = {}
    for f, spec, hint in declared:
        if spec.entry_key:
            values[f.name] = entry
            continue
        raw = _lookup(mapping, spec.path)
        if raw is MISSING:
            if f.default is MISSING:
                raise InputError(f"{where.label}: missing key '{where.name(spec.path)}'")
            values[f.name] = f.default
            continue
        values[f.name] = _value(hint, spec, raw, _Where(where.label, where.prefix + spec.path), context)
    return schema_cls(**values)


def _key_tree(paths: list[tuple[str, ...]]) -> dict:
    """The declared keys as a nested dict; a declared key (a leaf) is None."""
    tree: dict = {}
    for path in paths:
        node = tree
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = None
    return tree


def _refuse_unknown(mapping: Mapping, tree: dict, where: _Where, path: tuple[str, ...]) -> None:
    for k, v in mapping.items():
        if k not in tree:
            raise InputError(f"{where.label}: unknown key '{where.name(path + (str(k),))}'")
        if tree[k] is not None:
            if not isinstance(v, Mapping):
                raise where.error(path + (k,), "must be a mapping")
            _refuse_unknown(v, tree[k], where, path + (k,))


def _lookup(mapping: Mapping, path: tuple[str, ...]) -> Any:
    node: Any = mapping
    for part in path:
        if not isinstance(node, Mapping) or part not in node:
            return MISSING
        node = node[part]
    return node


def _value(hint: Any, spec: Spec, raw: Any, where: _Where, context: Mapping[str, Any]) -> Any:
    args = typing.get_args(hint)
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        if raw is None and type(None) in args:
            return None
        (hint,) = [a for a in args if a is not type(None)]
        args = typing.get_args(hint)
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return _build(typing.cast(type, hint), raw, where, context, None)
    if origin is Mapping:
        return _records(args[1], raw, where, context)
    if hint is np.ndarray or origin is tuple:
        return _vector(hint is np.ndarray, spec, raw, where)
    if hint is float:
        return _number(spec, raw, where, context)
    if hint is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise where.error((), f"must be an integer, got {raw!r}")
        _check_bounds(spec, raw, where)
        return raw
    if hint is bool:
        if not isinstance(raw, bool):
            raise where.error((), f"must be true or false, got {raw!r}")
        return raw
    if hint is str:
        if not isinstance(raw, str) or (spec.choices is not None and raw not in spec.choices):
            allowed = f"one of {', '.join(spec.choices)}" if spec.choices is not None else "a string"
            raise where.error((), f"must be {allowed}, got {raw!r}")
        return raw
    raise TypeError(f"no validation for the type {hint!r} of '{where.name(())}'")


def _records(record_cls: type, raw: Any, where: _Where, context: Mapping[str, Any]) -> dict[int, Any]:
    _require_mapping(raw, where)
    out = {}
    for k, entry in raw.items():
        if isinstance(k, bool) or not isinstance(k, int):
            raise InputError(f"{where.label}: key '{where.name((str(k),))}' must be an integer")
        out[k] = _build(record_cls, entry, _Where(where.label, where.prefix + (str(k),)), context, k)
    return out


def _number(spec: Spec, raw: Any, where: _Where, context: Mapping[str, Any]) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        hint = " (YAML reads an exponent without a sign as text: write 1.0e+7, not 1.0e7)" if _numeric_text(raw) else ""
        raise where.error((), f"must be a number, got {raw!r}{hint}")
    val = float(raw)
    if not math.isfinite(val):
        raise where.error((), f"must be a finite number, got {raw!r}")
    _check_bounds(spec, val, where)
    if spec.unit is not None and UNITS[spec.unit] != 1.0:
        val = val * UNITS[spec.unit]
    if spec.plus is not None:
        val = val + float(_context_value(context, spec.plus))
    return val


def _numeric_text(raw: Any) -> bool:
    if not isinstance(raw, str):
        return False
    try:
        float(raw)
    except ValueError:
        return False
    return True


def _vector(as_array: bool, spec: Spec, raw: Any, where: _Where) -> Any:
    if not isinstance(raw, list) or (spec.length is not None and len(raw) != spec.length):
        count = "" if spec.length is None else f"{spec.length} "
        raise where.error((), f"must be a list of {count}numbers, got {raw!r}")
    vals = [_number(spec, x, where, {}) for x in raw]
    return np.asarray(vals, dtype=float) if as_array else tuple(vals)


def _check_bounds(spec: Spec, val: float, where: _Where) -> None:
    for bound, ok, sign in (
        (spec.gt, lambda b: val > b, ">"),
        (spec.ge, lambda b: val >= b, ">="),
        (spec.lt, lambda b: val < b, "<"),
        (spec.le, lambda b: val <= b, "<="),
    ):
        if bound is not None and not ok(bound):
            raise where.error(
                (), f"must be {sign} {bound:g}{'' if spec.unit is None else ' ' + spec.unit}, got {val!r}"
            )


def _context_value(context: Mapping[str, Any], dotted: str) -> Any:
    head, *rest = dotted.split(".")
    val = context[head]
    for part in rest:
        val = getattr(val, part)
    return val

"""Typed field specifications: one description per scene field drives parsing, validation, JSON output and the
JSON Schema, so the three can never disagree."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import re
import reprlib
from dataclasses import dataclass
from typing import Any


class SceneError(ValueError):
    """A scene that cannot be used: names the file, the field (a JSON path) and what is allowed."""

    def __init__(self, field: str, message: str, source: str | None = None):
        self.field = field
        self.message = message
        self.source = source
        super().__init__(self._text())

    def _text(self) -> str:
        where = f"{self.source}: " if self.source else ""
        return f"{where}{self.field or '(scene)'}: {self.message}"

    def with_source(self, source: str) -> "SceneError":
        return SceneError(self.field, self.message, source)


_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxlist, _SHOW.maxtuple, _SHOW.maxdict, _SHOW.maxstring, _SHOW.maxother = 3, 6, 6, 4, 60, 60
SHOW_CHARS = 80


def shown(value: Any) -> str:
    """A value as an error message quotes it: at most ~80 characters (a 200,000-number list is not echoed back)."""
    text = _SHOW.repr(value)
    return text if len(text) <= SHOW_CHARS else text[:SHOW_CHARS - 3] + "..."


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _finite(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(path, f"expected a number, got {type(value).__name__} {shown(value)}")
    if not math.isfinite(value):
        raise SceneError(path, f"{shown(value)} is not finite; allowed: finite numbers")
    return float(value)


class Spec:
    def parse(self, value: Any, path: str) -> Any:
        raise NotImplementedError

    def dump(self, value: Any) -> Any:
        return value

    def schema(self) -> dict:
        raise NotImplementedError


@dataclass(frozen=True)
class Number(Spec):
    minimum: float | None = None
    maximum: float | None = None
    also: tuple[float, ...] = ()  # isolated values allowed outside the range (spot cutoff 180)

    def parse(self, value, path):
        v = _finite(value, path)
        if v in self.also:
            return v
        if (self.minimum is not None and v < self.minimum) or (self.maximum is not None and v > self.maximum):
            extra = "".join(f" or exactly {a:g}" for a in self.also)
            raise SceneError(path, f"{v:g} is out of range; allowed: [{self.minimum:g}, {self.maximum:g}]{extra}"
                             if self.maximum is not None else f"{v:g} is out of range; allowed: >= {self.minimum:g}")
        return v

    def schema(self):
        s: dict = {"type": "number"}
        if self.minimum is not None:
            s["minimum"] = self.minimum
        if self.maximum is not None:
            s["maximum"] = self.maximum
        if self.also:
            return {"anyOf": [s] + [{"const": a} for a in self.also]}
        return s


@dataclass(frozen=True)
class Integer(Spec):
    minimum: int
    maximum: int

    def parse(self, value, path):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(path, f"expected an integer, got {shown(value)}")
        if not self.minimum <= value <= self.maximum:
            raise SceneError(path, f"{value} is out of range; allowed: {self.minimum} to {self.maximum}")
        return value

    def schema(self):
        return {"type": "integer", "minimum": self.minimum, "maximum": self.maximum}


@dataclass(frozen=True)
class Boolean(Spec):
    def parse(self, value, path):
        if not isinstance(value, bool):
            raise SceneError(path, f"expected true or false, got {shown(value)}")
        return value

    def schema(self):
        return {"type": "boolean"}


@dataclass(frozen=True)
class Text(Spec):
    pattern: str | None = None  # a regular expression the whole string must match
    max_length: int | None = None
    what: str = ""  # the pattern in words, for the error message

    def parse(self, value, path):
        if not isinstance(value, str):
            raise SceneError(path, f"expected a string, got {shown(value)}")
        if self.max_length is not None and len(value) > self.max_length:
            raise SceneError(path, f"is {len(value)} characters long; allowed: at most {self.max_length}")
        if self.pattern is not None and not _compiled(self.pattern).fullmatch(value):
            raise SceneError(path, f"{shown(value)} is not allowed; allowed: {self.what or self.pattern}")
        return value

    def schema(self):
        s: dict = {"type": "string"}
        if self.pattern is not None:
            s["pattern"] = f"^{self.pattern}$"
        if self.max_length is not None:
            s["maxLength"] = self.max_length
        return s


@functools.lru_cache(maxsize=None)
def _compiled(pattern: str) -> re.Pattern:
    return re.compile(pattern)


@dataclass(frozen=True)
class Choice(Spec):
    choices: tuple[str, ...]

    def parse(self, value, path):
        if value not in self.choices:
            raise SceneError(path, f"{shown(value)} is not allowed; allowed values: {', '.join(self.choices)}")
        return value

    def schema(self):
        return {"enum": list(self.choices)}


@dataclass(frozen=True)
class Vector(Spec):
    """A fixed-size vector; shorter forms are accepted and padded (GL's (x, y) -> (x, y, 0, 1))."""

    size: int
    accept: tuple[int, ...]
    pad: tuple[float, ...] = ()

    def parse(self, value, path):
        if not isinstance(value, (list, tuple)) or len(value) not in self.accept:
            sizes = " or ".join(str(a) for a in self.accept)
            raise SceneError(path, f"expected a list of {sizes} numbers, got {shown(value)}")
        if self.is_normal(value):
            return tuple(value)
        v = [_finite(x, _join(path, i)) for i, x in enumerate(value)]
        v += list(self.pad[len(v) - self.size:]) if len(v) < self.size else []
        return tuple(v)

    def all_normal(self, values) -> bool:
        """is_normal for every item of a list, in C-speed passes (a lit sphere has thousands of vertices)."""
        flat = itertools.chain.from_iterable
        return (set(map(type, values)) <= _SEQUENCES and set(map(len, values)) <= {self.size}
                and set(map(type, flat(values))) <= {float} and math.isfinite(sum(flat(values))))

    def is_normal(self, value) -> bool:
        """The stored form but for being a list (JSON's): full size, finite floats (the common case, checked
        fast; a sum past the float range goes the slow way, which names no error for it)."""
        return (type(value) in _SEQUENCES and len(value) == self.size
                and all(type(x) is float for x in value) and math.isfinite(sum(value)))

    def schema(self):
        return {"type": "array", "items": {"type": "number"},
                "minItems": min(self.accept), "maxItems": max(self.accept)}


_SEQUENCES = {tuple, list}  # a vector as Python builds it, or as JSON loads it
_ROW = Vector(4, (4,))


@dataclass(frozen=True)
class Matrix(Spec):
    """A 4x4 matrix as four rows (row-major, as written on paper; GL loads it transposed)."""

    def parse(self, value, path):
        if type(value) in _SEQUENCES and len(value) == 4 and _ROW.all_normal(value):
            return tuple(map(tuple, value))  # four rows of four finite floats
        if not isinstance(value, (list, tuple)) or len(value) != 4:
            raise SceneError(path, f"expected 4 rows of 4 numbers, got {shown(value)}")
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, (list, tuple)) or len(row) != 4:
                raise SceneError(_join(path, i), f"expected a row of 4 numbers, got {shown(row)}")
            rows.append(tuple(_finite(x, _join(_join(path, i), j)) for j, x in enumerate(row)))
        return tuple(rows)

    def dump(self, value):
        return [list(r) for r in value]

    def schema(self):
        row = {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}
        return {"type": "array", "items": row, "minItems": 4, "maxItems": 4}


@dataclass(frozen=True)
class ListOf(Spec):
    item: Spec
    min_items: int = 0

    def parse(self, value, path):
        if not isinstance(value, (list, tuple)):
            raise SceneError(path, f"expected a list, got {shown(value)}")
        if len(value) < self.min_items:
            raise SceneError(path, f"expected at least {self.min_items} item(s), got {len(value)}")
        if isinstance(self.item, Vector) and self.item.all_normal(value):
            return tuple(map(tuple, value))  # long vertex lists, built or loaded: one fast pass, paths only for errors
        return tuple(self.item.parse(v, _join(path, i)) for i, v in enumerate(value))

    def dump(self, value):
        if type(self.item).dump is Spec.dump:  # items stored as they are dumped (vertex tuples): no per-item call
            return list(value)
        return [self.item.dump(v) for v in value]

    def schema(self):
        return {"type": "array", "items": self.item.schema(), "minItems": self.min_items}


@dataclass(frozen=True)
class Optional(Spec):
    inner: Spec

    def parse(self, value, path):
        return None if value is None else self.inner.parse(value, path)

    def dump(self, value):
        return None if value is None else self.inner.dump(value)

    def schema(self):
        return {"anyOf": [self.inner.schema(), {"type": "null"}]}


@dataclass(frozen=True)
class Record(Spec):
    """A nested dataclass whose fields carry their own specs."""

    cls: type

    def parse(self, value, path):
        if isinstance(value, self.cls):  # built in Python: its __post_init__ has validated it
            return value
        if not isinstance(value, dict):
            raise SceneError(path, f"expected an object, got {shown(value)}")
        specs = {f.name: f for f in dataclasses.fields(self.cls)}
        unknown = sorted(set(value) - set(specs))
        if unknown:
            key = unknown[0] if len(unknown[0]) <= SHOW_CHARS else unknown[0][:SHOW_CHARS - 3] + "..."
            raise SceneError(_join(path, key), f"unknown key; allowed keys: {', '.join(specs)}")
        kwargs = {}
        for name, f in specs.items():
            if name in value:
                kwargs[name] = f.metadata["spec"].parse(value[name], _join(path, name))
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise SceneError(_join(path, name), "required key is missing")
        try:
            return self.cls(**kwargs)
        except SceneError as e:
            raise SceneError(_join(path, e.field) if e.field else path, e.message) from None

    def dump(self, value):
        return {f.name: f.metadata["spec"].dump(getattr(value, f.name)) for f in dataclasses.fields(self.cls)
                if not (f.metadata.get("omit_default") and getattr(value, f.name) == f.default)}

    def schema(self):
        fields = dataclasses.fields(self.cls)
        s = {"type": "object", "additionalProperties": False,
             "properties": {f.name: _described(f.metadata["spec"].schema(), f.metadata["doc"]) for f in fields},
             "required": [f.name for f in fields
                          if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]}
        if self.cls.__doc__:
            s["description"] = " ".join(self.cls.__doc__.split())
        return s


@dataclass(frozen=True)
class Parameters(Spec):
    """A flat JSON object of scalars, kept as ordered (name, value) pairs so scenes stay immutable."""

    def parse(self, value, path):
        if isinstance(value, (tuple, list)) and all(isinstance(p, (tuple, list)) and len(p) == 2 for p in value):
            value = dict(value)  # the stored form, as a scene built in Python holds it
        if not isinstance(value, dict):
            raise SceneError(path, f"expected an object of name: value, got {shown(value)}")
        for k, v in value.items():
            if not isinstance(k, str):
                raise SceneError(path, f"parameter names are strings, got {shown(k)}")
            if not isinstance(v, (str, int, float, bool)) or (isinstance(v, float) and not math.isfinite(v)):
                raise SceneError(_join(path, k), f"expected a string, finite number or boolean, got {shown(v)}")
        return tuple(value.items())

    def dump(self, value):
        return dict(value)

    def schema(self):
        return {"type": "object", "additionalProperties": {"type": ["string", "number", "boolean"]}}


def validate_fields(obj: Any) -> None:
    """Check every field of a spec'd dataclass instance against its spec, as parsing JSON does, and store the
    normalized value (short vectors padded, integers of number fields as floats). Called from __post_init__, so a
    scene built in Python obeys the same rules as one read from a file."""
    for f in dataclasses.fields(obj):
        spec = f.metadata.get("spec")
        if spec is None:
            continue
        value = getattr(obj, f.name)
        checked = spec.parse(value, f.name)
        if checked is not value:
            object.__setattr__(obj, f.name, checked)


class Validated:
    """Base of the scene dataclasses: every field is checked against its spec when an instance is made."""

    def __post_init__(self):
        validate_fields(self)


def replace_checked_fields(instance: Validated, **changes: Any) -> Any:
    """A copy of an instance that was validated when it was made, with fields replaced by the same values in another
    form, without checking them again (the worker's packed vertex arrays: float64 copies of validated tuples, which
    the field specs, written for JSON values, would refuse)."""
    import copy
    new = copy.copy(instance)  # copies without calling __init__ (and so __post_init__)
    for name, value in changes.items():
        object.__setattr__(new, name, value)
    return new


def _described(schema: dict, doc: str) -> dict:
    return {**schema, "description": doc} if doc else schema


def field(spec: Spec, default: Any = dataclasses.MISSING, doc: str = "", omit_default: bool = False) -> Any:
    """A dataclass field carrying its spec (and a description for the schema).

    omit_default: for a field added after scenes were published, left out of the JSON while it holds its default,
    so that every existing scene keeps its text and its content hash (and with it its golden images)."""
    meta = {"spec": spec, "doc": doc, "omit_default": omit_default}
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed")
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)

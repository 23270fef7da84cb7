"""Validated, frozen, hashable parameter sets, and their TOML form.

A scene's parameters are a frozen dataclass deriving from :class:`Params`; each field is made
with :func:`param`, which carries its unit, its allowed range and a one-line description. The
same metadata validates values, reads TOML (unknown keys are errors) and writes the
documentation table shown by ``lmpdem run SCENE --help``.

Example:
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class P(Params):
    ...     diameter_m: float = param(0.005, unit="m", doc="sphere diameter", lo=0, lo_open=True)
    >>> P.from_mapping({"diameter_m": 0.004}).diameter_m
    0.004
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, ClassVar, TypeVar, get_type_hints

from .checks import check_choice, check_number
from .errors import ConfigError, InputError

T = TypeVar("T", bound="Params")


def param(default: Any, *, doc: str, unit: str = "", lo: float | None = None,
          hi: float | None = None, lo_open: bool = False, hi_open: bool = False,
          choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field with its unit, range and description."""
    meta = {"doc": doc, "unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open,
            "hi_open": hi_open, "choices": choices}
    return dataclasses.field(default=default, metadata=meta)


class Params:
    """Base of every parameter set: checks each field against its metadata on creation."""

    # every subclass is a dataclass; declared (not set) so type checkers take the classes and
    # their instances for dataclasses (``dataclasses.fields``, ``replace``, ``asdict``)
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def __post_init__(self) -> None:
        hints = get_type_hints(type(self))
        for f in dataclasses.fields(self):
            _check_field(f, hints[f.name], getattr(self, f.name), type(self).__name__)

    @classmethod
    def from_mapping(cls: type[T], data: dict[str, Any], source: str | None = None) -> T:
        """Build from a mapping (e.g. a TOML table); unknown keys are errors."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            where = f" in {source}" if source else ""
            raise ConfigError(
                f"unknown parameter(s) {', '.join(map(repr, unknown))}{where}; "
                f"{cls.__name__} takes: {', '.join(sorted(names))}.")
        try:
            return cls(**data)
        except InputError as exc:
            if source:
                raise type(exc)(f"{exc} (in {source})") from None
            raise

    def replace(self: T, **changes: Any) -> T:
        """A copy with some values changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain values, for the manifest."""
        return dataclasses.asdict(self)

    @classmethod
    def describe(cls) -> str:
        """One line per parameter: name, unit, default, allowed range, description."""
        rows = []
        for f in dataclasses.fields(cls):
            m = f.metadata
            rng = _range_text(m, "|") or "any"
            unit = f" [{m['unit']}]" if m.get("unit") else ""
            rows.append(f"  {f.name}{unit} = {f.default!r}  range {rng}\n      {m.get('doc', '')}")
        return "\n".join(rows)


def _range_text(m: Any, sep: str) -> str:
    """A field's allowed values as text: ``one of a|b``, ``(0, 1]``, or empty for any."""
    if m.get("choices"):
        return "one of " + sep.join(m["choices"])
    if m.get("lo") is None and m.get("hi") is None:
        return ""
    lo = "-inf" if m["lo"] is None else f"{m['lo']:g}"
    hi = "inf" if m["hi"] is None else f"{m['hi']:g}"
    return f"{'(' if m['lo_open'] else '['}{lo}, {hi}{')' if m['hi_open'] else ']'}"


def toml_template(cls: type[Params], title: str = "") -> str:
    """A TOML config with every parameter, its description, unit and range as comments and its
    default as the value (parameters whose default is 'none' are left commented out)."""
    lines = [f"# {title}" if title else f"# {cls.__name__}", ""]
    for f in dataclasses.fields(cls):
        m = f.metadata
        unit = f" [{m['unit']}]" if m.get("unit") else ""
        rng = _range_text(m, ", ")
        lines.append(f"# {m.get('doc', '')}{unit}{'; range ' + rng if rng else ''}")
        value = f.default
        if value is None:
            lines.append(f"# {f.name} =")
        else:
            lines.append(f"{f.name} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _check_field(f: dataclasses.Field, hint: Any, value: Any, owner: str) -> None:
    m = f.metadata
    name = f.name
    src = owner
    if value is None and "None" in str(hint):
        return
    if hint is bool or hint == "bool":
        if not isinstance(value, bool):
            raise InputError(f"{name} = {value!r} ({src}) must be true or false.")
        return
    if hint is str or m.get("choices"):
        if not isinstance(value, str):
            raise InputError(f"{name} = {value!r} ({src}) must be a string.")
        if m.get("choices"):
            check_choice(name, value, m["choices"], source=src)
        return
    integer = hint is int or str(hint).startswith("int")
    if integer or hint is float or "float" in str(hint):
        check_number(name, value, lo=m.get("lo"), hi=m.get("hi"), lo_open=m.get("lo_open", False),
                     hi_open=m.get("hi_open", False), unit=m.get("unit", ""), source=src,
                     integer=integer)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML config; a missing or malformed file is a :class:`ConfigError`."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {p} does not exist; give the path of a .toml file.")
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {p} is not valid TOML: {exc}.") from None
    except OSError as exc:
        raise ConfigError(f"config file {p} cannot be read: {exc.strerror}.") from None

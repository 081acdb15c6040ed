"""The case-file schema: each key declared once, validated, written and documented.

A case section is a dataclass whose fields are declared with :func:`option` (type
from the annotation, default, unit, one-line help, allowed values or range); the
:class:`fsi.config.case.Case` lists its sections with :func:`section`. From that one
declaration this module

- validates parsed TOML (:func:`build`: type, finiteness, choices, range),
- writes a case as TOML (:func:`to_toml`, the ``case.toml`` of a run),
- renders ``docs/case-format.md`` (:func:`markdown`; prose that is not about one key
  is in the template ``fsi/case_format.md``).

Regenerate the doc with ``python -m fsi.config.schema > docs/case-format.md``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

TEMPLATE = Path(__file__).with_name("case_format.md")
REGENERATE = "python -m fsi.config > docs/case-format.md"
PETSC_NAME = re.compile(r"[A-Za-z0-9_]+")

Bound = float | str | None
"""A range end: a number, or the name of another key of the same section."""
Scalar = str | int | float | bool
"""A PETSc option value."""


class CaseError(ValueError):
    """A case file (or override) that cannot be run."""


@dataclass(frozen=True)
class Spec:
    """What a case key means and allows (the metadata of its dataclass field)."""

    help: str  # one line: what the key is (case.toml comment, start of the doc entry)
    unit: str = ""  # SI unit; "" for dimensionless
    doc: str = ""  # further explanation, in the doc only
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] | None = None
    gt: Bound = None
    ge: Bound = None
    lt: Bound = None
    le: Bound = None
    note: str = ""  # appended to the message when the range is violated
    also: str = ""  # conditions checked elsewhere (several keys), for the doc
    sizes: tuple[int, ...] = ()  # a list's allowed lengths (default: the default's)

    def allowed_choices(self) -> tuple[str, ...] | None:
        return self.choices() if callable(self.choices) else self.choices


def option(default: Any = dataclasses.MISSING, *, factory: Callable[[], Any] | None = None,
           help: str, **spec: Any) -> Any:
    """A dataclass field of a case section: ``default`` (or ``factory``) plus a :class:`Spec`."""
    meta = {"spec": Spec(help=help, **spec)}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


def section(cls: type, *, many: bool = False) -> Any:
    """A field of :class:`~fsi.config.case.Case`: ``[cls]`` table, or ``[[cls]]`` tables if many."""
    meta = {"section": cls, "many": many}
    return field(default_factory=list if many else cls, metadata=meta)


def sections(case_cls: type) -> Iterator[tuple[str, type, bool]]:
    """(name, dataclass, many) of each section of ``case_cls``, in declaration order."""
    for f in dataclasses.fields(case_cls):
        if "section" in f.metadata:
            yield f.name, f.metadata["section"], f.metadata["many"]


def keys(cls: type) -> Iterator[tuple[str, Any, Any, Spec]]:
    """(name, type, default, spec) of each key of the section dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    obj = cls()
    for f in dataclasses.fields(cls):
        if "spec" in f.metadata:
            yield f.name, hints[f.name], getattr(obj, f.name), f.metadata["spec"]


# ---------------------------------------------------------------------- validation
SHOWN = 200  # characters of a value a message shows whole


def shown(value: Any) -> str:
    """``repr(value)``, its middle elided past :data:`SHOWN` characters (a huge list in
    a case file gives a readable message)."""
    r = repr(value)
    if len(r) <= SHOWN:
        return r
    items = f", {len(value)} items" if isinstance(value, list | dict | str) else ""
    return f"{r[:SHOWN - 60]} ... {r[-40:]} ({len(r)} characters{items})"


def fail(src: str, key: str, value: Any, allowed: str) -> CaseError:
    """The one form of every case message: file, key, value, what is allowed."""
    return CaseError(f"{src}: {key} = {shown(value)}: {allowed}")


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def coerce(src: str, key: str, value: Any, kind: Any, default: Any, spec: Spec) -> Any:
    """``value`` as the declared type ``kind``; ints are accepted for floats, every
    number must be finite."""
    if kind is bool:
        if not isinstance(value, bool):
            raise fail(src, key, value, "must be true or false")
        return value
    if kind is float:
        if not _number(value):
            raise fail(src, key, value, f"must be a number ({spec.unit or 'SI units'})")
        if not math.isfinite(value):
            raise fail(src, key, value, "must be a finite number")
        return float(value)
    if kind is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise fail(src, key, value, "must be an integer")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise fail(src, key, value, "must be a string")
        return value
    origin = typing.get_origin(kind)
    if origin is list:
        sizes = spec.sizes or (len(default),)
        what = "a list of " + " or ".join(_count(n) for n in sizes) + " numbers"
        what += {(2,): " [x, y]", (2, 3): " ([x, y], or [x, y, z] in 3D)",
                 (3,): " [x, y, z]"}.get(sizes, "")
        what += (f" in {spec.unit}" if spec.unit else "") + ", all finite"
        if (not isinstance(value, list) or len(value) not in sizes
                or not all(_number(v) and math.isfinite(v) for v in value)):
            raise fail(src, key, value, f"must be {what}")
        return [float(v) for v in value]
    if origin is dict:
        return _petsc_table(src, key, value)
    raise AssertionError(f"{key}: no coercion for {kind}")


def _count(n: int) -> str:
    return {1: "one", 2: "two", 3: "three"}.get(n, str(n))


def _petsc_table(src: str, key: str, value: Any) -> dict[str, Scalar]:
    """A table of PETSc option names (no dash, no prefix) to scalar values."""
    if not isinstance(value, dict):
        raise fail(src, key, value, "must be a table of PETSc options (name = value)")
    out: dict[str, Scalar] = {}
    for name, v in value.items():
        label = f"{key}.{name}"
        if not PETSC_NAME.fullmatch(name):
            raise fail(src, label, v, "a PETSc option name has only letters, digits and _ "
                                      "(no leading '-', no prefix)")
        if name.startswith("fsi_"):
            raise fail(src, label, v, "give the option without its prefix (fsi_...)")
        if isinstance(v, float) and not math.isfinite(v):
            raise fail(src, label, v, "must be a finite number")
        if not isinstance(v, str | int | float | bool):
            raise fail(src, label, v, "must be a string, integer, float or boolean")
        out[name] = v
    return out


def _fmt_bound(b: float) -> str:
    return f"{b:g}"


def check(src: str, label: str, value: Any, spec: Spec) -> None:
    """Choices and the numeric (not the other-key) range of one value."""
    choices = spec.allowed_choices()
    if choices is not None and value not in choices:
        raise fail(src, label, value, "allowed: " + ", ".join(repr(c) for c in choices))
    for op, bound in _bounds(spec):
        if not isinstance(bound, str):
            _compare(src, label, value, op, bound, _fmt_bound(bound), spec)


def _bounds(spec: Spec) -> list[tuple[str, float | str]]:
    pairs = ((">", spec.gt), (">=", spec.ge), ("<", spec.lt), ("<=", spec.le))
    return [(op, b) for op, b in pairs if b is not None]


def _compare(src: str, label: str, value: float, op: str, bound: float, text: str,
             spec: Spec) -> None:
    ok = {">": value > bound, ">=": value >= bound, "<": value < bound, "<=": value <= bound}
    if not ok[op]:
        note = f" ({spec.note})" if spec.note else ""
        raise fail(src, label, value, f"must be {op} {text}{note}")


def build(src: str, cls: type, data: Any, label: str) -> Any:
    """A ``cls`` section from its parsed TOML table, every key checked."""
    if not isinstance(data, dict):
        raise fail(src, label, data, "must be a table")
    obj = cls()
    declared = {name: (kind, default, spec) for name, kind, default, spec in keys(cls)}
    for key, value in data.items():
        if key not in declared:
            raise fail(src, f"{label}.{key}", value,
                       "unknown key; allowed: " + ", ".join(declared))
        kind, default, spec = declared[key]
        v = coerce(src, f"{label}.{key}", value, kind, default, spec)
        check(src, f"{label}.{key}", v, spec)
        setattr(obj, key, v)
    for key, (_, _, spec) in declared.items():  # bounds given by other keys, once all are set
        for op, bound in _bounds(spec):
            if isinstance(bound, str):
                limit = getattr(obj, bound)
                _compare(src, f"{label}.{key}", getattr(obj, key), op, limit,
                         f"{label}.{bound} = {limit:g}", spec)
    return obj


# ---------------------------------------------------------------------- TOML out
def toml_value(v: Any) -> str:
    """``v`` as a TOML value (floats exact: repr)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def to_toml(d: dict[str, Any], case_cls: type | None = None) -> str:
    """A case dict (as from ``Case.to_dict``) as TOML; a section's dict-valued keys
    become sub-tables (``[solver.stokes]``). With ``case_cls`` each known key gets its
    unit and one-line help as a comment."""
    specs: dict[tuple[str, str], Spec] = {}
    if case_cls is not None:
        for name, cls, _ in sections(case_cls):
            specs.update({(name, k): s for k, _, _, s in keys(cls)})

    def body(sec: str, table: dict[str, Any], header: str) -> list[str]:
        lines = [header]
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        for k, v in table.items():
            if k in subs:
                continue
            line = f"{k} = {toml_value(v)}"
            spec = specs.get((sec, k))
            if spec is not None:
                line += "  # " + (f"[{spec.unit}] " if spec.unit else "") + spec.help
                if (choices := spec.allowed_choices()) is not None:
                    line += f" ({' | '.join(choices)})"
            lines.append(line)
        lines.append("")
        for k, sub in subs.items():
            lines.append(f"[{sec}.{k}]")
            lines += [f"{n} = {toml_value(v)}" for n, v in sub.items()]
            lines.append("")
        return lines

    lines: list[str] = []
    for sec, table in d.items():
        if isinstance(table, list):
            for item in table:
                lines += body(sec, item, f"[[{sec}]]")
        else:
            out = body(sec, table, f"[{sec}]")
            lines += out[2:] if out[1:2] == [""] else out  # no empty [sec] before [sec.x]
    return "\n".join(lines)


# ---------------------------------------------------------------------- documentation
def _num(v: float) -> str:
    """A short TOML number: 17.0, 0.0015, 3e-4, 3.7e10."""
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return repr(float(v))
    mant, exp = f"{v:.12e}".split("e")
    return f"{mant.rstrip('0').rstrip('.')}e{int(exp)}"


def _doc_value(v: Any) -> str:
    if isinstance(v, bool | str):
        return toml_value(v)
    if isinstance(v, int | float):
        return _num(v)
    if isinstance(v, list):
        return "[" + ", ".join(_doc_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{}" if not v else toml_value(v)
    return str(v)


def _allowed(kind: Any, default: Any, spec: Spec) -> str:
    choices = spec.allowed_choices()
    if choices is not None:
        text = ", ".join(f"`{toml_value(c)}`" for c in choices)
    elif kind is bool:
        text = "bool"
    elif kind is str:
        text = "string"
    elif typing.get_origin(kind) is list:
        text = " or ".join(_count(n) for n in spec.sizes or (len(default),)) + " numbers"
    elif typing.get_origin(kind) is dict:
        text = "PETSc options"
    else:
        text = _range_text(spec, "integer" if kind is int else "number")
    if spec.note:
        text += f" ({spec.note})"
    if spec.also:
        text += "; " + spec.also
    return text


def _range_text(spec: Spec, what: str) -> str:
    def show(b: float | str) -> str:
        if isinstance(b, str):
            return f"`{b}`"
        return str(int(b)) if b == int(b) and abs(b) < 1e5 else _num(b)

    lo = next(((op, b) for op, b in _bounds(spec) if op[0] == ">"), None)
    hi = next(((op, b) for op, b in _bounds(spec) if op[0] == "<"), None)
    if lo and hi and not isinstance(lo[1], str) and not isinstance(hi[1], str):
        left = "(" if lo[0] == ">" else "["
        right = ")" if hi[0] == "<" else "]"
        return f"{left}{show(lo[1])}, {show(hi[1])}{right}"
    parts = [f"{op} {show(b)}" for op, b in _bounds(spec)]
    return ", ".join(parts) if parts else what


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def table(cls: type) -> str:
    """The markdown table of a section's keys."""
    rows = ["| key | default | allowed | unit | meaning |", "|---|---|---|---|---|"]
    for name, kind, default, spec in keys(cls):
        meaning = spec.help + (". " + spec.doc if spec.doc else "")
        rows.append(f"| `{name}` | `{_doc_value(default)}` | {_cell(_allowed(kind, default, spec))}"
                    f" | {spec.unit or '-'} | {_cell(meaning)} |")
    return "\n".join(rows)


def markdown(case_cls: type, template: str | None = None) -> str:
    """``docs/case-format.md``: the template with each ``{{fields:NAME}}`` line
    replaced by the table of section NAME (every section must appear once)."""
    text = TEMPLATE.read_text() if template is None else template
    for name, cls, _ in sections(case_cls):
        marker = "{{fields:" + name + "}}"
        if text.count(marker) != 1:
            raise ValueError(f"template: {marker} must appear once")
        text = text.replace(marker, table(cls))
    if left := re.findall(r"\{\{fields:[^}]*\}\}", text):
        raise ValueError(f"template: unknown sections {left}")
    head = ("<!-- Generated from fsi/config/case.py and fsi/config/case_format.md by "
            f"`{REGENERATE}`; edit those, not this file. -->\n\n")
    return head + text

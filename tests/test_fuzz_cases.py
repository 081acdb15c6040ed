"""Fuzzed case files: Hypothesis mutations of every shipped case (demos/**/*.toml that
is not a study): a value of another type, a number off by 1e6 (or 1e-6, negated, zero),
a missing key or section, an unknown key, unicode, a huge list or many particles, the
file text cut or corrupted. Checking the case (:func:`fsi.config.case.load`, what
``fsi run`` does before it starts) must give a Case or one :class:`CaseError` naming
the file (exit 2), never another exception (a traceback), and within a time limit."""

from __future__ import annotations

import datetime as _dt
import json
import re
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fsi.config.case import CaseError, load

DEMOS = Path(__file__).parents[1] / "demos"
CASES = sorted(p for p in DEMOS.rglob("*.toml")
               if not re.search(r"(?m)^base\s*=", p.read_text(encoding="utf-8")))
LIMIT = 10.0  # s: the longest a check may take (measured: at most ~2 s, 1000 particles)
MESSAGE_LIMIT = 2000  # characters: one readable message, not a dump of the input


# ------------------------------------------------------------------ TOML out
def _key(k: str) -> str:
    return _string(k)


def _string(s: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's; DEL must be escaped too)."""
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # nan, inf, -inf, 1e+16 are TOML
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, _dt.datetime | _dt.date | _dt.time):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps(data: dict[str, Any]) -> str:
    """``data`` as TOML: the top-level values first, then one table per section."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{_key(k)}]")
            lines += [f"{_key(kk)} = {_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def test_dumps_round_trips():
    """The writer the mutations use gives back what it was given (every shipped case)."""
    for p in CASES:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
        assert tomllib.loads(dumps(data)) == data, p


# ------------------------------------------------------------------ mutations
TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=12)
SCALARS = st.one_of(
    st.integers(), st.integers(min_value=-2**70, max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.booleans(), TEXT,
    st.sampled_from(["", "svk", "rigid", "ellipse", "strong", "é", "Ω", "💥", "1e3"]),
    st.datetimes(), st.dates())
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=4),
                   st.dictionaries(TEXT, SCALARS, max_size=3))


def _places(node: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path (dict keys and list indices) inside ``node``."""
    out = []
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else [])
    for k, v in items:
        out.append((*path, k))
        out += _places(v, (*path, k))
    return out


def _parent(data: Any, path: tuple[Any, ...]) -> Any:
    for k in path[:-1]:
        data = data[k]
    return data


@dataclass(frozen=True)
class Mutant:
    """A mutated case: the shipped one, what was done, the text (not in the repr)."""

    source: Path
    how: str
    text: str = field(repr=False)


@st.composite
def mutated(draw: st.DrawFn) -> Mutant:
    """A shipped case mutated once."""
    source = draw(st.sampled_from(CASES))
    text = source.read_text(encoding="utf-8")
    data = tomllib.loads(text)
    places = _places(data)
    kind = draw(st.sampled_from(["type", "scale", "missing", "unknown", "huge", "particles",
                                 "unicode", "cut", "bytes"]))
    if kind == "cut":
        at = draw(st.integers(0, len(text)))
        return Mutant(source, f"cut at {at}", text[:at])
    if kind == "bytes":
        at = draw(st.integers(0, len(text)))
        junk = draw(st.sampled_from(["\x00", "\ufeff", "[", "]]", "=", '"', "\\", "\x7f",
                                     "\u2028", "💥", "\n[[particles]]\n"]))
        return Mutant(source, f"{junk!r} at {at}", text[:at] + junk + text[at:])
    path = draw(st.sampled_from(places))
    parent, key = _parent(data, path), path[-1]
    if kind == "type":
        parent[key] = draw(VALUES)
    elif kind == "scale":
        numbers = [p for p in places if isinstance(_parent(data, p)[p[-1]], int | float)
                   and not isinstance(_parent(data, p)[p[-1]], bool)]
        path = draw(st.sampled_from(numbers)) if numbers else path
        parent, key = _parent(data, path), path[-1]
        factor = draw(st.sampled_from([1e6, 1e-6, -1.0, 0.0, 1e300, 1e-300]))
        if isinstance(parent[key], int | float) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * factor
    elif kind == "missing":
        del parent[key]
    elif kind == "unknown":
        table = parent if isinstance(parent, dict) else data
        table[draw(TEXT)] = draw(VALUES)
    elif kind == "huge":
        n = draw(st.sampled_from([1000, 100_000]))
        parent[key] = [draw(SCALARS)] * n
    elif kind == "particles":
        parts = data.get("particles")
        if isinstance(parts, list) and parts:
            data["particles"] = parts * draw(st.sampled_from([2, 50, 1000]))
    else:  # unicode: a string value or a key replaced by non-ASCII text
        odd = draw(st.sampled_from(["ellipsé", "Ω", "💥", "\u200b", "ｓｖｋ", "rigid\u0301"]))
        if isinstance(parent, dict) and draw(st.booleans()):
            parent[odd] = parent.pop(key)
        else:
            parent[key] = odd
    return Mutant(source, f"{kind} at {path}", dumps(data))


def check(tmp_path: Path, case: Mutant) -> str:
    """Load the mutated case: a Case, or one CaseError naming the file; the outcome."""
    how = case.how
    f = tmp_path / f"fuzz_{case.source.parent.name}_{case.source.name}"
    f.write_text(case.text, encoding="utf-8")
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # an overflow on the way is a check missing
            load(f)
        outcome = "valid"
    except CaseError as err:
        msg = str(err)
        assert msg.startswith(str(f)), (how, msg)
        assert len(msg) < MESSAGE_LIMIT, (how, len(msg), msg[:300])
        outcome = "error"
    wall = time.perf_counter() - t0
    assert wall < LIMIT, (how, wall)
    return outcome


FUZZ = settings(derandomize=True, database=None, deadline=None, print_blob=False,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


@settings(FUZZ, max_examples=40)
@given(case=mutated())
def test_fuzzed_cases(tmp_path: Path, case: Mutant):
    """40 mutated cases (the same ones every run): a Case or one CaseError each."""
    check(tmp_path, case)


@pytest.mark.validate
@settings(FUZZ, max_examples=1000)
@given(case=mutated())
def test_fuzzed_cases_many(tmp_path: Path, case: Mutant):
    """1000 mutated cases."""
    check(tmp_path, case)


def test_shipped_cases_validate():
    """What the mutations start from: every shipped case validates."""
    assert len(CASES) >= 18
    for p in CASES:
        load(p)

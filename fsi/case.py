"""Case files: dataclasses, TOML loading, defaults and validation.

Every key is checked before any work starts. A problem raises :class:`CaseError`
whose message names the file, the key, the value given and what is allowed;
the command line turns it into exit status 2.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import geometries
from fsi import polygon


class CaseError(ValueError):
    """A case file (or override) that cannot be run."""


@dataclass
class Flow:
    kind: str = "double_couette"  # double_couette | poiseuille
    viscosity: float = 17.0  # Pa s
    wall_speed: float = 0.0015  # m/s, Couette: top wall +wall_speed, bottom -wall_speed
    max_speed: float = 0.006  # m/s, Poiseuille centreline speed at the inlet


@dataclass
class Channel:
    length: float = 0.06  # m, window length
    height: float = 0.02  # m, full height 2h; walls at y = -h and y = +h
    follow: bool = False  # re-centre the window on the particles at every remesh


@dataclass
class Particle:
    shape: str = "ellipse"
    length: float = 0.009  # m, long axis
    aspect_ratio: float = 3.0
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])  # m
    angle: float = 0.0  # degrees, long axis from +x, counter-clockwise
    density: float = 1300.0  # kg/m^3
    model: str = "rigid"  # rigid | svk
    youngs_modulus: float = 37e9  # Pa
    poisson_ratio: float = 0.3
    damping_ratio: float = 0.0
    plane: str = "strain"  # strain | stress
    curvature: float = 0.0  # 1/m, svk: start bent to this centreline curvature, at rest
    law: str = "svk"  # svk model's material law: svk | neo_hookean

    def shape_object(self) -> geometries.Shape:
        return geometries.make(self.shape, self.length, self.aspect_ratio)


@dataclass
class Time:
    dt: float = 0.025  # s
    end: float = 10.0  # s
    stop_after_turn: float = 0.0  # degrees; > 0: stop once particle 0 has turned this far


@dataclass
class Coupling:
    scheme: str = "strong"  # strong | explicit (svk); rigid particles are always implicit
    split: str = "auto"  # strong: auto | load (solid takes force) | motion (takes velocity)
    tolerance: float = 1e-6  # strong: relative interface velocity residual
    max_iterations: int = 50  # strong: coupling iterations per step
    reuse: int = 2  # strong: IQN-ILS keeps this many past steps' secant information


@dataclass
class Mesh:
    size_near: float = 3e-4  # m, fluid element size on the particle boundaries
    size_far: float = 3e-3  # m, fluid element size far from the particles
    refine_distance: float = 0.01  # m, distance over which the size grows near -> far
    solid_size: float = 0.0  # m, svk element size (0: size_near)
    curved: bool = True  # second-order (curved) particle boundaries in the fluid


@dataclass
class Output:
    every: int = 10  # write fields every this many steps (0: never)
    fields: bool = True
    figures: bool = True
    progress: bool = True


@dataclass
class Case:
    flow: Flow = field(default_factory=Flow)
    channel: Channel = field(default_factory=Channel)
    particles: list[Particle] = field(default_factory=list)
    time: Time = field(default_factory=Time)
    coupling: Coupling = field(default_factory=Coupling)
    mesh: Mesh = field(default_factory=Mesh)
    output: Output = field(default_factory=Output)
    source: str = "<case>"

    @property
    def shear_rate(self) -> float:
        """Couette shear rate wall_speed / h [1/s]."""
        return self.flow.wall_speed / (0.5 * self.channel.height)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("source")
        return d


SECTIONS: dict[str, type] = {
    "flow": Flow,
    "channel": Channel,
    "time": Time,
    "coupling": Coupling,
    "mesh": Mesh,
    "output": Output,
}

CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    ("flow", "kind"): ("double_couette", "poiseuille"),
    ("particles", "model"): ("rigid", "svk"),
    ("particles", "plane"): ("strain", "stress"),
    ("particles", "law"): ("svk", "neo_hookean"),
    ("coupling", "scheme"): ("strong", "explicit"),
    ("coupling", "split"): ("auto", "load", "motion"),
}

# (section, key) -> (lower bound, strict?, upper bound or None)
RANGES: dict[tuple[str, str], tuple[float, bool, float | None]] = {
    ("flow", "viscosity"): (0.0, True, None),
    ("flow", "wall_speed"): (0.0, False, None),
    ("flow", "max_speed"): (0.0, False, None),
    ("channel", "length"): (0.0, True, None),
    ("channel", "height"): (0.0, True, None),
    ("particles", "length"): (0.0, True, None),
    ("particles", "aspect_ratio"): (1.0, False, 1000.0),
    ("particles", "angle"): (-1e6, False, 1e6),
    ("particles", "density"): (0.0, True, None),
    ("particles", "youngs_modulus"): (0.0, True, None),
    ("particles", "poisson_ratio"): (-1.0, True, 0.5),
    ("particles", "damping_ratio"): (0.0, False, 1.0),
    ("particles", "curvature"): (-1e12, False, 1e12),
    ("time", "dt"): (0.0, True, None),
    ("time", "end"): (0.0, True, None),
    ("time", "stop_after_turn"): (0.0, False, None),
    ("mesh", "size_near"): (0.0, True, None),
    ("mesh", "size_far"): (0.0, True, None),
    ("mesh", "refine_distance"): (0.0, False, None),
    ("mesh", "solid_size"): (0.0, False, None),
    ("output", "every"): (0.0, False, None),
    ("coupling", "tolerance"): (0.0, True, 1.0),
    ("coupling", "max_iterations"): (1.0, False, None),
    ("coupling", "reuse"): (0.0, False, None),
}


def _fail(src: str, key: str, value: Any, allowed: str) -> CaseError:
    return CaseError(f"{src}: {key} = {value!r}: {allowed}")


def _coerce(src: str, key: str, value: Any, default: Any) -> Any:
    """Check ``value`` has the type of ``default``; ints are accepted for floats."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _fail(src, key, value, "must be true or false")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(src, key, value, "must be a number (SI units)")
        if not math.isfinite(value):
            raise _fail(src, key, value, "must be a finite number")
        return float(value)
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise _fail(src, key, value, "must be an integer")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise _fail(src, key, value, "must be a string")
        return value
    if isinstance(default, list):
        if (
            not isinstance(value, list)
            or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)
        ):
            raise _fail(src, key, value, "must be a list of two numbers [x, y] in m")
        return [float(v) for v in value]
    raise AssertionError(key)


def _check_value(src: str, section: str, key: str, label: str, value: Any) -> None:
    choices = CHOICES.get((section, key))
    if choices is not None and value not in choices:
        raise _fail(src, label, value, "allowed: " + ", ".join(repr(c) for c in choices))
    rng = RANGES.get((section, key))
    if rng is not None:
        lo, strict, hi = rng
        if (strict and value <= lo) or (not strict and value < lo):
            raise _fail(src, label, value, f"must be {'>' if strict else '>='} {lo:g}")
        if hi is not None and value > hi:
            raise _fail(src, label, value, f"must be <= {hi:g}")


def _build(src: str, cls: type, data: Any, label: str, section: str) -> Any:
    if not isinstance(data, dict):
        raise _fail(src, label, data, "must be a table")
    obj = cls()
    names = [f for f in obj.__dataclass_fields__ if f != "source"]
    for key, value in data.items():
        if key not in names:
            raise _fail(src, f"{label}.{key}", value, "unknown key; allowed: " + ", ".join(names))
        v = _coerce(src, f"{label}.{key}", value, getattr(obj, key))
        _check_value(src, section, key, f"{label}.{key}", v)
        setattr(obj, key, v)
    return obj


def from_dict(data: dict[str, Any], source: str = "<case>") -> Case:
    """Build and validate a :class:`Case` from parsed TOML."""
    src = source
    allowed = [*SECTIONS, "particles"]
    for key in data:
        if key not in allowed:
            raise _fail(src, key, data[key], "unknown section; allowed: " + ", ".join(allowed))
    case = Case(source=src)
    for name, cls in SECTIONS.items():
        if name in data:
            setattr(case, name, _build(src, cls, data[name], name, name))
    parts = data.get("particles")
    if parts is None or not isinstance(parts, list) or not parts:
        raise _fail(src, "particles", parts, "need at least one [[particles]] table")
    shapes = geometries.catalogue()
    for i, p in enumerate(parts):
        label = f"particles[{i}]"
        part = _build(src, Particle, p, label, "particles")
        if part.shape not in shapes:
            raise _fail(src, f"{label}.shape", part.shape, "allowed: " + ", ".join(shapes))
        if part.curvature != 0.0:
            if part.model != "svk":
                raise _fail(src, f"{label}.curvature", part.curvature,
                            "only an svk particle can start bent (model = \"svk\")")
            if abs(part.curvature) * part.length > 2.0 * math.pi * 0.9:
                raise _fail(src, f"{label}.curvature", part.curvature,
                            f"|curvature| * length must be < 0.9 * 2 pi (length "
                            f"{part.length:g} m)")
        if part.shape == "square" and part.aspect_ratio != 1.0:
            if "aspect_ratio" in p:
                raise _fail(src, f"{label}.aspect_ratio", part.aspect_ratio, "a square has 1")
            part.aspect_ratio = 1.0
        case.particles.append(part)
    _check_case(case)
    return case


def _check_case(case: Case) -> None:
    """Checks that involve several keys: geometry, time stepping, mesh sizes."""
    src = case.source
    h = 0.5 * case.channel.height
    half = 0.5 * case.channel.length
    gap = case.mesh.size_near
    if case.mesh.size_far < case.mesh.size_near:
        raise _fail(src, "mesh.size_far", case.mesh.size_far, "must be >= mesh.size_near")
    if case.time.dt > case.time.end:
        raise _fail(src, "time.dt", case.time.dt, f"must be <= time.end = {case.time.end:g}")
    polys = []
    for i, p in enumerate(case.particles):
        shape = p.shape_object()
        if p.length / p.aspect_ratio < 2 * case.mesh.size_near:
            raise _fail(
                src, f"particles[{i}].length", p.length,
                f"short axis {p.length / p.aspect_ratio:g} m must be >= 2 mesh.size_near",
            )
        poly = shape.placed(np.array(p.center), math.radians(p.angle))
        label = f"particles[{i}].center"
        if poly[:, 1].max() > h - gap or poly[:, 1].min() < -h + gap:
            raise _fail(
                src, label, p.center,
                f"particle touches or crosses a wall (walls at y = +-{h:g} m, "
                f"keep a gap of at least mesh.size_near = {gap:g} m)",
            )
        if poly[:, 0].max() > half - gap or poly[:, 0].min() < -half + gap:
            raise _fail(
                src, label, p.center,
                f"particle is outside the channel window x in [{-half:g}, {half:g}] m",
            )
        polys.append(poly)
    for i in range(len(polys)):
        for j in range(i):
            if polygon.distance(polys[i], polys[j]) < gap:
                raise _fail(
                    src, f"particles[{i}].center", case.particles[i].center,
                    f"overlaps particles[{j}] (or is closer than mesh.size_near = {gap:g} m)",
                )


def parse_override(text: str) -> tuple[list[str], Any]:
    """``section.key=value`` (or ``particles.0.key=value``) -> (path, value).

    The value is read as TOML (numbers, booleans, lists, quoted strings); anything
    that is not valid TOML is taken as a bare string.
    """
    if "=" not in text:
        raise CaseError(f"--set {text!r}: expected section.key=value")
    path, raw = text.split("=", 1)
    keys = [k for k in path.strip().split(".") if k]
    if len(keys) < 2:
        raise CaseError(f"--set {text!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return keys, value


def apply_override(data: dict[str, Any], keys: list[str], value: Any, src: str) -> None:
    """Set ``value`` at ``keys`` in the parsed TOML ``data``."""
    node: Any = data
    if keys[0] == "particles":
        parts = data.setdefault("particles", [{}])
        if keys[1].isdigit():
            idx = int(keys[1])
            if idx >= len(parts):
                raise _fail(src, f"particles[{idx}]", value, f"there are {len(parts)} particles")
            node, keys = parts[idx], keys[2:]
        else:
            for p in parts:
                p[keys[1]] = value
            return
    else:
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        keys = keys[-1:]
    if len(keys) != 1 or not isinstance(node, dict):
        raise CaseError(f"{src}: --set {'.'.join(keys)}: not a key")
    node[keys[0]] = value


def load(path: str | Path, overrides: list[str] | None = None) -> Case:
    """Read, override and validate a case file."""
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise CaseError(f"{src}: no such case file")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{src}: not valid TOML: {err}") from None
    for text in overrides or []:
        keys, value = parse_override(text)
        apply_override(data, keys, value, src)
    return from_dict(data, src)


def to_toml(d: dict[str, Any]) -> str:
    """Write a case dict (as from :meth:`Case.to_dict`) as TOML."""
    def fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, float):
            return repr(v)
        if isinstance(v, list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return str(v)
    lines: list[str] = []
    for sec, body in d.items():
        if isinstance(body, list):
            for item in body:
                lines.append(f"[[{sec}]]")
                lines += [f"{k} = {fmt(v)}" for k, v in item.items()]
                lines.append("")
        else:
            lines.append(f"[{sec}]")
            lines += [f"{k} = {fmt(v)}" for k, v in body.items()]
            lines.append("")
    return "\n".join(lines)

"""Problem files: read and write an :class:`EyeModel` as TOML (and read OpenSim ``.osim`` models).

A problem file declares its units (length ``mm`` or ``m``, mass ``g`` or ``kg``; forces
``f0`` always in N) and is converted to SI (m, kg) on loading. The loader checks what the
dataclasses cannot (TOML syntax, keys, units, value types); every other check, ranges
included (see :mod:`eomopt.model.eye`), is done by :class:`Muscle` and
:class:`EyeModel`, which are given the file name so that each error names the file, the
muscle and the field. A path ending in ``.osim`` is read by :mod:`eomopt.model.osim`.
Schema::

    [problem]
    name = "kim2020"
    provenance = "..."                         # optional
    units = { length = "mm", mass = "g" }
    wrap_mode = "insertion"                    # optional: "insertion" | "eyeball" | "sphere"
    strength_mode = "moment"                   # optional: "moment" | "capacity"
    mirrored = false                           # optional: data of a left eye mirrored into this frame

    [globe]
    mass = 7.5
    radius = 11.99
    # optional: inertia (mass unit × length unit², about any axis through the centre)

    [orbit]                                    # optional: passive orbital tissue
    stiffness = 2.225e-3                       # N·m/rad
    damping = 0.0                              # N·m·s/rad
    cubic_stiffness = 3.453e-3                 # optional: N·m/rad³ (orbital and hold loads)

    [muscles.LR]                               # all six of LR, MR, SR, IR, SO, IO
    origin = [-13.0, -34.0, -1.0]
    insertion = [10.08, 6.50, 0.0]
    pulley = [12.0, -8.0, -0.33]
    strength = 1.0
    # optional: wrap_radius, optimal_length, tendon_slack_length (length unit), f0 (N),
    # via_points = [[x, y, z], ...] (length unit; orbit-fixed, between origin and pulley),
    # wrap_centre = [x, y, z] (length unit; wrap_mode = "sphere" only),
    # pennation_deg (pennation angle at optimal fibre length, degrees)
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import tomllib
from pathlib import Path

import numpy as np

from eomopt.errors import ProblemError
from eomopt.model.bundled import (  # noqa: F401 - part of this module's API
    BUNDLED_OSIM,
    DEFAULT_PROBLEM,
    PROBLEMS_DIR,
    bundled_name,
    bundled_problems,
)
from eomopt.model.eye import EyeModel, Muscle

logger = logging.getLogger(__name__)

#: Size of one unit in SI (m or kg).
LENGTH_UNITS = {"mm": 1e-3, "m": 1.0}
MASS_UNITS = {"g": 1e-3, "kg": 1.0}

# Allowed keys of each table; True = required.
_TOP_KEYS = {"problem": True, "globe": True, "muscles": True, "orbit": False}
_PROBLEM_KEYS = {"name": True, "provenance": False, "units": True, "wrap_mode": False, "strength_mode": False,
                 "mirrored": False}
_UNIT_KEYS = {"length": True, "mass": True}
_GLOBE_KEYS = {"mass": True, "radius": True, "inertia": False}
_ORBIT_KEYS = {"stiffness": False, "damping": False, "cubic_stiffness": False}
_POINTS = ("origin", "insertion", "pulley")
_MUSCLE_KEYS = {
    **dict.fromkeys(_POINTS, True), "strength": True, "wrap_radius": False, "optimal_length": False, "f0": False,
    "tendon_slack_length": False, "pennation_deg": False, "via_points": False, "wrap_centre": False,
}
_OPTIONAL_LENGTHS = ("wrap_radius", "optimal_length", "tendon_slack_length")

def resolve_problem(spec: str | os.PathLike) -> Path:
    """Find a problem file.

    Args:
        spec: a path to an existing file (``.toml`` or ``.osim``), or the name of a
            bundled problem (``"kim2020"``, ``"kim2020.toml"``, ``"upat-v1"``, ...).

    Returns:
        The path as given if it exists, else the bundled file in :data:`PROBLEMS_DIR`.

    Raises:
        ProblemError: neither exists (the message lists the bundled problems), or the path
            exists and is not a regular file (the message says what it is: a directory, a
            symbolic link loop, ...).
    """
    from eomopt.files import input_file_problem

    path = Path(spec)
    problem = input_file_problem(path)
    if problem is None:
        return path
    if path.parent == Path("."):
        if path.name in BUNDLED_OSIM:
            return PROBLEMS_DIR / BUNDLED_OSIM[path.name]
        stem = path.name.removesuffix(".toml")
        bundled = PROBLEMS_DIR / f"{stem}.toml"
        if bundled.is_file():
            return bundled
    if problem == "not found":
        names = ", ".join(bundled_problems())
        raise ProblemError(f"file not found; bundled problems: {names}", file=spec)
    # a directory, a symbolic link loop, a FIFO ...: say what it is, not "file not found"
    raise ProblemError(f"{problem}; expected a problem file (.toml or .osim)", file=spec)


def problem_hash(spec: str | os.PathLike, short: bool = False) -> str:
    """SHA-256 of a problem file's bytes, for provenance headers.

    Args:
        spec: path or bundled name (see :func:`resolve_problem`).
        short: return only the first 12 hex digits.

    Returns:
        The hex digest.
    """
    digest = hashlib.sha256(resolve_problem(spec).read_bytes()).hexdigest()
    return digest[:12] if short else digest


def load_problem(spec: str | os.PathLike = DEFAULT_PROBLEM) -> EyeModel:
    """Load a problem file into a validated :class:`EyeModel` in SI units (m, kg, N).

    Args:
        spec: path or bundled name (see :func:`resolve_problem`); a ``.osim`` file is
            read as an OpenSim model (:func:`eomopt.model.osim.load_osim`).

    Returns:
        The model, muscles in the order LR, MR, SR, IR, SO, IO.

    Raises:
        ProblemError: the file is missing, is not valid TOML, or breaks the schema; the
            error names the file and, where it applies, the muscle and the field.
    """
    path = resolve_problem(spec)
    if path.suffix.lower() == ".osim":
        from eomopt.model.osim import load_osim

        return load_osim(path)
    file = str(path)
    from eomopt.files import InputFileError, read_toml

    try:
        data = read_toml(path)  # at most MAX_INPUT_BYTES, nested at most MAX_TOML_DEPTH deep
    except InputFileError as exc:
        raise ProblemError(str(exc), file=file) from None
    except OSError as exc:
        raise ProblemError(f"cannot read it: {exc.strerror or exc}", file=file) from None
    except tomllib.TOMLDecodeError as exc:
        # e.g. "Cannot declare ('muscles', 'LR') twice (at line 20, column 13)"
        dup = re.search(r"\('muscles', '([^']+)'", str(exc))
        raise ProblemError(f"invalid TOML: {exc}", file=file, muscle=dup and dup.group(1)) from None

    _check_table(data, _TOP_KEYS, "the top level", file=file)
    problem = _check_table(data["problem"], _PROBLEM_KEYS, "[problem]", file=file, field="problem")
    units = _check_table(problem["units"], _UNIT_KEYS, "problem.units", file=file, field="units", prefix="units.")
    length = _unit(units["length"], LENGTH_UNITS, file=file, field="units.length")
    mass = _unit(units["mass"], MASS_UNITS, file=file, field="units.mass")
    globe = _check_table(data["globe"], _GLOBE_KEYS, "[globe]", file=file, field="globe")
    orbit = _check_table(data.get("orbit", {}), _ORBIT_KEYS, "[orbit]", file=file, field="orbit")
    table = data["muscles"]
    if not isinstance(table, dict):
        raise ProblemError("expected a table of muscles [muscles.LR] ...", file=file, field="muscles")
    seen: dict[str, str] = {}
    for name in table:
        other = seen.setdefault(name.upper(), name)
        if other != name:
            raise ProblemError(
                f"muscle defined twice ('{other}' and '{name}'; names are case-sensitive, use '{name.upper()}')",
                file=file, muscle=name.upper(),
            )

    options = {
        key: _string(problem[key], file=file, field=key) for key in ("wrap_mode", "strength_mode") if key in problem
    }
    if "mirrored" in problem:
        if not isinstance(problem["mirrored"], bool):
            raise ProblemError(f"expected true or false, got {problem['mirrored']!r}", file=file, field="mirrored")
        options["mirrored"] = problem["mirrored"]
    if "inertia" in globe:
        options["moment_of_inertia"] = _number(globe["inertia"], file=file, field="inertia") * mass * length**2
    for key, name in (("stiffness", "orbital_stiffness"), ("damping", "orbital_damping"),
                      ("cubic_stiffness", "orbital_cubic_stiffness")):
        if key in orbit:
            options[name] = _number(orbit[key], file=file, field=f"orbit.{key}")
    model = EyeModel(
        name=_string(problem["name"], file=file, field="name"),
        mass=_number(globe["mass"], file=file, field="mass") * mass,
        radius=_number(globe["radius"], file=file, field="radius") * length,
        muscles=tuple(_muscle(name, value, length, file=file) for name, value in table.items()),
        source=file,
        provenance=_string(problem.get("provenance", ""), file=file, field="provenance"),
        **options,
    )
    logger.debug("loaded problem %s from %s", model.name, file)
    return model


def dump_problem(model: EyeModel, path: str | os.PathLike) -> Path:
    """Write a model as a problem file in mm and g (f0 in N); optional fields only where set.

    ``load_problem(dump_problem(m, p))`` reproduces ``m`` to about 1e-15 relative.

    Args:
        model: the model (SI units).
        path: file to write; overwritten if it exists.

    Returns:
        The path written.
    """
    mm, g = LENGTH_UNITS["mm"], MASS_UNITS["g"]
    lines = [
        "# Written by eomopt.model.problem_file.dump_problem.",
        "[problem]",
        f"name = {_toml_string(model.name)}",
        f"provenance = {_toml_string(model.provenance)}",
        'units = { length = "mm", mass = "g" }',
        f"wrap_mode = {_toml_string(model.wrap_mode)}",
        f"strength_mode = {_toml_string(model.strength_mode)}",
        *(["mirrored = true"] if model.mirrored else []),
        "",
        "[globe]",
        f"mass = {_toml_float(model.mass / g)}",
        f"radius = {_toml_float(model.radius / mm)}",
        *([f"inertia = {_toml_float(model.moment_of_inertia / (g * mm * mm))}"]
          if model.moment_of_inertia is not None else []),
    ]
    orbit = [(key, getattr(model, name)) for key, name in (("stiffness", "orbital_stiffness"),
                                                           ("damping", "orbital_damping"),
                                                           ("cubic_stiffness", "orbital_cubic_stiffness"))]
    if any(v is not None for _, v in orbit):
        lines += ["", "[orbit]"] + [f"{key} = {_toml_float(v)}" for key, v in orbit if v is not None]
    vec = lambda v: f"[{', '.join(_toml_float(x / mm) for x in v)}]"  # noqa: E731
    for m in model.muscles:
        lines += ["", f"[muscles.{m.name}]"]
        lines += [f"{key} = {vec(getattr(m, key))}" for key in _POINTS]
        lines.append(f"strength = {_toml_float(m.strength)}")
        optional = [key for key in _OPTIONAL_LENGTHS if getattr(m, key) is not None]
        lines += [f"{key} = {_toml_float(getattr(m, key) / mm)}" for key in optional]
        if m.f0 is not None:
            lines.append(f"f0 = {_toml_float(m.f0)}")
        if m.pennation_angle is not None:
            lines.append(f"pennation_deg = {_toml_float(np.degrees(m.pennation_angle))}")
        if len(m.via_points):
            lines.append(f"via_points = [{', '.join(vec(v) for v in m.via_points)}]")
        if m.wrap_centre is not None:
            lines.append(f"wrap_centre = {vec(m.wrap_centre)}")
    path = Path(path)
    from eomopt.files import write_text_atomic  # atomic; refuses devices and folders

    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


# --- helpers --------------------------------------------------------------------------
def _check_table(value, keys: dict[str, bool], where: str, *, file, muscle=None, field=None, prefix="") -> dict:
    """Check that ``value`` is a table holding every required key of ``keys`` and no other."""
    if not isinstance(value, dict):
        raise ProblemError(f"expected a table {where}, got {value!r}", file=file, muscle=muscle, field=field)
    allowed = ", ".join(keys)
    for key in value:
        if key not in keys:
            raise ProblemError(
                f"unknown key '{key}' in {where}; allowed keys: {allowed}", file=file, muscle=muscle, field=prefix + key
            )
    for key, required in keys.items():
        if required and key not in value:
            needed = ", ".join(k for k, r in keys.items() if r)
            raise ProblemError(
                f"missing key '{key}' in {where}; required keys: {needed}; allowed keys: {allowed}",
                file=file, muscle=muscle, field=prefix + key,
            )
    return value


def _muscle(name: str, table, length: float, *, file: str) -> Muscle:
    """Build one :class:`Muscle` from its table, lengths scaled by ``length`` (m per unit)."""
    _check_table(table, _MUSCLE_KEYS, f"[muscles.{name}]", file=file, muscle=name)
    kw = {key: _vector(table[key], file=file, muscle=name, field=key) * length for key in _POINTS}
    for key, scale in (("strength", 1.0), ("wrap_radius", length), ("optimal_length", length), ("f0", 1.0),
                       ("tendon_slack_length", length)):
        if key in table:
            kw[key] = _number(table[key], file=file, muscle=name, field=key) * scale
    if "pennation_deg" in table:
        kw["pennation_angle"] = np.radians(_number(table["pennation_deg"], file=file, muscle=name, field="pennation_deg"))
    if "wrap_centre" in table:
        kw["wrap_centre"] = _vector(table["wrap_centre"], file=file, muscle=name, field="wrap_centre") * length
    if "via_points" in table:
        vias = table["via_points"]
        if not isinstance(vias, list):
            raise ProblemError(f"expected an array of points [[x, y, z], ...], got {vias!r}", file=file, muscle=name,
                               field="via_points")
        kw["via_points"] = [_vector(v, file=file, muscle=name, field=f"via_points[{k}]") * length
                            for k, v in enumerate(vias)]
    return Muscle(name=name, file=file, **kw)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value, *, file, muscle=None, field) -> float:
    """A TOML integer or float as a float (finiteness and sign are the dataclasses' checks)."""
    if not _is_number(value):
        raise ProblemError(f"expected a number, got {value!r}", file=file, muscle=muscle, field=field)
    return float(value)


def _vector(value, *, file, muscle, field) -> np.ndarray:
    """A TOML array of numbers (its length is checked by :class:`Muscle`)."""
    if not isinstance(value, list) or not all(_is_number(v) for v in value):
        raise ProblemError(
            f"expected an array of 3 numbers [x, y, z], got {value!r}", file=file, muscle=muscle, field=field
        )
    return np.array(value, dtype=float)


def _string(value, *, file, field) -> str:
    if not isinstance(value, str):
        raise ProblemError(f"expected a string, got {value!r}", file=file, field=field)
    return value


def _unit(value, units: dict[str, float], *, file, field) -> float:
    """Size in SI of a unit name such as ``"mm"``."""
    if not isinstance(value, str) or value not in units:
        raise ProblemError(f"unknown unit {value!r}; expected one of {', '.join(units)}", file=file, field=field)
    return units[value]


def _toml_float(value: float) -> str:
    """Shortest round-tripping decimal of a finite float; valid TOML."""
    return repr(float(value))


def _toml_string(value: str) -> str:
    """A TOML basic string (JSON escapes are valid TOML; TOML also forbids a raw DEL)."""
    return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")

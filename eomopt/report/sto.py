"""OpenSim storage files (``.sto``) of simulations and solved cases, for OpenSim users.

The format is OpenSim's tab-separated storage, version 1::

    NAME
    version=1
    nRows=N
    nColumns=M            (time included)
    inDegrees=yes
    key=value             (eomopt's metadata: units, problem, muscle names, ...)
    endheader
    time  col1  col2 ...

``opensim.TimeSeriesTable(path)`` reads it. Columns (SI; angles in degrees, hence
``inDegrees=yes``):

* ``force_{m}_N``: the muscle's tension (N) — the optimisation variable F times the
  model's tension scale (λ in ``moment`` strength mode, 1 in ``capacity`` mode);
* ``activation_{m}``: tension / F0 (the activation of an ideal force generator, F/F0);
* ``length_{m}_m``: the muscle's path length (m);
* ``yaw_deg``, ``pitch_deg``, ``roll_deg``: the orientation (Fick angles, deg).

A simulation has one row per output time (``time`` in s); solved cases have one row per
case, ``time`` the case number 0, 1, 2, ... and the case's motion, formulation, solver
and status in the header (``case0=...``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from eomopt.errors import InputError
from eomopt.files import write_text_atomic
from eomopt.mechanics.paths import batch_geometry
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import MUSCLES


def _clean(value) -> str:
    """A header value on one line, without '=' (OpenSim splits key=value at the first '=')."""
    return " ".join(str(value).replace("=", ":").split())


def write_sto(path, frame: pd.DataFrame, *, name: str, metadata: dict | None = None) -> Path:
    """Write ``frame`` (a ``time`` column, then numeric columns) as an OpenSim .sto file.

    Args:
        path: file to write (atomic).
        frame: the table; ``time`` must be its first column and strictly increasing.
        name: the storage's name (first line).
        metadata: extra ``key=value`` header lines.

    Raises:
        InputError: ``frame`` does not start with an increasing ``time`` column, or a
            value is not a finite number.
    """
    if list(frame.columns[:1]) != ["time"]:
        raise InputError(".sto tables start with a 'time' column")
    values = frame.to_numpy(dtype=float)
    if len(values) > 1 and not np.all(np.diff(values[:, 0]) > 0):
        raise InputError(".sto time column must be strictly increasing")
    lines = [_clean(name), "version=1", f"nRows={len(frame)}", f"nColumns={frame.shape[1]}", "inDegrees=yes"]
    lines += [f"{_clean(k)}={_clean(v)}" for k, v in (metadata or {}).items()]
    lines += ["endheader", "\t".join(frame.columns)]
    lines += ["\t".join("NaN" if math.isnan(v) else f"{v:.17g}" for v in row) for row in values]
    return write_text_atomic(path, "\n".join(lines) + "\n")


def _metadata(model: EyeModel) -> dict:
    meta = {
        "problem": model.name,
        "units": "force N (tension); activation = tension / F0; length m; angles deg; time s",
        "muscles": ",".join(MUSCLES),
        "f0_N": ",".join(f"{v:.17g}" for v in model.f0),
        "strength_mode": model.strength_mode,
        "generator": "eomopt",
    }
    if model.mirrored:
        meta["mirrored"] = "left eye mirrored into the right-eye frame (x -> -x)"
    return meta


def _quantities(model: EyeModel, forces: np.ndarray, lengths: np.ndarray, fick: np.ndarray) -> dict:
    tension = forces * model.tension_scale[None, :]
    cols = {}
    for i, m in enumerate(MUSCLES):
        cols[f"force_{m}_N"] = tension[:, i]
    for i, m in enumerate(MUSCLES):
        cols[f"activation_{m}"] = tension[:, i] / model.f0[i]
    for i, m in enumerate(MUSCLES):
        cols[f"length_{m}_m"] = lengths[:, i]
    for k, a in enumerate(("yaw_deg", "pitch_deg", "roll_deg")):
        cols[a] = fick[:, k]
    return cols


def simulation_sto(result, model: EyeModel, path) -> Path:
    """Write a :class:`~eomopt.analysis.simulate.SimulationResult` as .sto (one row per output time)."""
    h = result.history
    forces = h[[f"force_{m}_N" for m in MUSCLES]].to_numpy(dtype=float)
    lengths = h[[f"length_{m}_m" for m in MUSCLES]].to_numpy(dtype=float)
    fick = h[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy(dtype=float)
    frame = pd.DataFrame({"time": h["t_s"].to_numpy(dtype=float), **_quantities(model, forces, lengths, fick)})
    s = result.summary
    meta = _metadata(model) | {"motion": s["motion"], "muscle_set": s["muscles"], "formulation": s["formulation"],
                               "solver": s["solver"], "rows": "output times of the simulation"}
    return write_sto(path, frame, name=f"eomopt simulate {result.label}", metadata=meta)


def solve_sto(frame: pd.DataFrame, model: EyeModel, path) -> Path:
    """Write solved cases (rows of the solve table) as .sto: ``time`` = case number."""
    if frame.empty:
        raise InputError("no cases to write")
    fick = frame[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy(dtype=float)
    lengths = batch_geometry(model, fick).lengths
    forces = frame[[f"force_{m}_N" for m in MUSCLES]].to_numpy(dtype=float)
    out = pd.DataFrame({"time": np.arange(len(frame), dtype=float), **_quantities(model, forces, lengths, fick)})
    meta = _metadata(model) | {"rows": "one per solved case; time = case number"}
    for k, row in enumerate(frame.itertuples(index=False)):
        meta[f"case{k}"] = (f"motion {row.motion}, muscles {row.muscles}, formulation {row.formulation}, "
                            f"solver {row.solver}, status {row.status}, hill {row.hill}")
    return write_sto(path, out, name="eomopt solve", metadata=meta)

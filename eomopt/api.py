"""The commands as Python calls, for scripts and notebooks: :func:`sweep`, :func:`search`, :func:`simulate`.

Each takes the command line's options as keyword arguments of the same names
(``--max-size`` is ``max_size``) and returns what the command writes, as pandas:

=====================================  ==============================================
``eomopt.sweep(spec)``                 the sweep's table: a DataFrame with exactly the
                                       CSV's columns and dtypes (``eomopt sweep``)
``eomopt.search(motion=...)``          a :class:`SearchResult`; ``.to_frame()`` is
                                       the ``--output`` CSV of ``eomopt search``
``eomopt.simulate(motion=...)``        a SimulationResult; ``.to_frame()`` is the
                                       history CSV of ``eomopt simulate --output``
=====================================  ==============================================

This module sits above ``analysis`` and below ``cli``; it adds no computation of its own.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from eomopt.errors import InputError


def _problem(problem):
    """An EyeModel from a model, a problem file or a bundled name (default kim2020)."""
    from eomopt.model.eye import EyeModel
    from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem, resolve_problem

    if isinstance(problem, EyeModel):
        return problem
    return load_problem(resolve_problem(DEFAULT_PROBLEM if problem is None else problem))


def sweep(spec, *, output=None, resume: bool = False, executor: str = "local", workers: int | None = None,
          scheduler: str | None = None, progress: bool | None = False):
    """Run a sweep and return its table (``eomopt sweep SPEC``).

    Args:
        spec: a spec file, a bundled spec's name (``gaze-field``), a dict of the TOML's content, or a
            SweepSpec. A dict's relative problem paths are resolved from the current folder.
        output: also keep the CSV there (with its timing sidecar); default: a temporary folder,
            removed on return.
        resume: re-use the checkpoints of an interrupted run on ``output``.
        executor: ``local`` (processes on this machine) or ``dask`` (a dask.distributed cluster).
        workers: worker processes (default: number of CPUs).
        scheduler: dask scheduler address (``executor="dask"``).
        progress: show progress (default off).

    Returns:
        A pandas DataFrame with exactly the columns and dtypes of the CSV ``eomopt sweep`` writes
        (``docs/tables.md``), in its row order.

    Raises:
        SweepSpecError: the spec is invalid (names the key).
        InputError: a bad ``workers`` or ``executor``.
    """
    from eomopt.analysis.sweep.runner import SweepSchema, run_sweep
    from eomopt.analysis.sweep.spec import SweepSpec, load_spec, spec_from_dict

    if isinstance(spec, SweepSpec):
        pass
    elif isinstance(spec, dict):
        spec = spec_from_dict(spec, file="<dict>")
    elif isinstance(spec, (str, os.PathLike)):
        spec = load_spec(spec)
    else:
        raise InputError(f"sweep spec: expected a file, a bundled name, a dict or a SweepSpec, got {spec!r}")
    schema = SweepSchema.of(spec)
    if output is not None:
        run = run_sweep(spec, output, resume=resume, engine=executor, workers=workers, scheduler=scheduler,
                        progress=progress)
        return _read_table(run.output, schema)
    with tempfile.TemporaryDirectory(prefix="eomopt-sweep-") as tmp:
        run = run_sweep(spec, Path(tmp) / f"{spec.name}.csv", engine=executor, workers=workers,
                        scheduler=scheduler, progress=progress)
        return _read_table(run.output, schema)


def _read_table(path, schema):
    """The CSV ``path`` read back with the schema's columns and dtypes (the floats round-trip: 17 digits)."""
    import pandas as pd

    types = schema.types
    strings = [c for c, t in types.items() if t == "str"]
    frame = pd.read_csv(path, dtype={c: str for c in strings}, keep_default_na=False,
                        na_values={c: [""] for c, t in types.items() if t == "float"})
    frame = schema.table.validate(frame, what=f"sweep table {path}")
    pd_types = {"str": object, "float": "float64", "int": "int64", "bool": "bool"}
    return frame.astype({c: pd_types[t] for c, t in types.items()})


def search(*, problem=None, motion=None, torque=None, magnitude: float | None = None, orientation=None,
           hill: bool = False, max_size: int = 6, rtol: float | None = None,
           method: str = "exact"):
    """Test every muscle subset against each target (``eomopt search``).

    Args:
        problem: EyeModel, problem file or bundled name (default kim2020).
        motion: a primitive motion, several (a list or ``"a,b"``) or ``"all"`` (the default when no
            ``torque`` is given); exclusive with ``torque``.
        torque: one torque vector (N·m), 3 numbers or ``"TX,TY,TZ"``.
        magnitude: torque magnitude (N·m); default I·α for 10° in 0.1 s.
        orientation: Fick angles (yaw, pitch, roll) in degrees, ``"Y,P,R"`` or an Orientation.
        hill: Hill force bounds at the orientation.
        max_size: largest subset size tested (1..6).
        rtol: tolerance of the balance test (default 1e-9).
        method: ``exact`` (the exact engine, every answer checked; the default) or ``lp`` (a HiGHS
            balance LP and QP solvers per subset).

    Returns:
        A :class:`~eomopt.analysis.search.SearchResult` of the targets in turn (``[i]``: target i
        alone); ``.to_frame()`` gives the CSV's table.
    """
    import numpy as np

    from eomopt.analysis.search import DEFAULT_RTOL, SearchResult, search_subsets
    from eomopt.mechanics.motions import parse_motions, parse_torque
    from eomopt.mechanics.orientation import parse_orientation

    if motion is not None and torque is not None:
        raise InputError("give motion or torque, not both")
    model = _problem(problem)
    if orientation is None or isinstance(orientation, str):
        orientation = parse_orientation(orientation, "orientation")
    if torque is not None:
        vec = parse_torque(torque) if isinstance(torque, str) else np.asarray(torque, dtype=float)
        targets = [dict(torque=vec)]
    else:
        names = parse_motions(",".join(motion) if isinstance(motion, (list, tuple)) else (motion or "all"))
        targets = [dict(motion=m) for m in names]
    rtol = DEFAULT_RTOL if rtol is None else rtol
    return SearchResult.concat(
        search_subsets(model, orientation=orientation, hill=hill, max_size=max_size, rtol=rtol, magnitude=magnitude,
                       engine=method, **t) for t in targets)


def simulate(*, problem=None, motion=None, torque_axis=None, muscles=None, formulation: str = "l2",
             solver: str | None = None, angle: float | None = None, accel: float | None = None,
             duration: float = 0.1, start=None, orbital_load: bool = False, hill: bool = False,
             freeze_geometry: bool = False, steps: int | None = None, max_step: float | None = None,
             rtol: float | None = None, method: str = "RK45", progress: bool | None = False):
    """Simulate a motion from rest (``eomopt simulate``); arguments as the command line's (units: deg, s, rad/s²).

    ``rtol`` sets the integrator's relative tolerance and, as the command line does, atol = rtol × 1e-3.

    Returns:
        The :class:`~eomopt.analysis.simulate.SimulationResult`; ``.to_frame()`` is its history
        (the CSV ``eomopt simulate --output`` writes), ``.summary`` its summary.
    """
    from eomopt.analysis.simulate import simulate as run
    from eomopt.mechanics.orientation import parse_orientation

    if isinstance(start, str):
        start = parse_orientation(start, "start")
    kwargs = {} if rtol is None else dict(rtol=rtol, atol=rtol * 1e-3)
    return run(_problem(problem), motion=motion, torque_axis=torque_axis, angle_deg=angle, accel=accel,
               duration_s=duration, formulation=formulation, solver=solver, muscles=muscles, hill=hill,
               orbital_load=orbital_load, start=start, max_step=max_step, n_steps=steps,
               freeze_geometry=freeze_geometry, method=method, progress=progress, **kwargs)

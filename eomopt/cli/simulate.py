"""``eomopt simulate``: an eye motion (constant acceleration or a saccade) with geometry that follows the eye.

    eomopt simulate [--problem P] --motion M [--muscles ...] [--formulation F] [--solver S]
                    [--angle DEG | --accel RAD_S2] [--duration S] [--profile constant|saccade]
                    [--load inertial|orbital] [--orbital-load] [--hill] [--output DIR]

Prints the summary; with ``--output DIR`` also writes ``DIR/<label>.csv`` (the history),
``DIR/<label>.png`` (the figure) and ``DIR/<label>-summary.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from eomopt.cli.common import check_distinct_outputs, check_number, check_outputs, check_positive_int, load_problem_arg, naming
from eomopt.errors import InputError
from eomopt.files import write_text_atomic
from eomopt.mechanics.fick import FICK_RULE

#: Most fixed steps accepted (equal to :data:`eomopt.analysis.simulate.MAX_STEPS`, tested; not imported here).
MAX_STEPS = 100_000
#: Most force solves of the adaptive integrator (equal to :data:`eomopt.analysis.simulate.MAX_RHS_EVALUATIONS`, tested).
MAX_RHS_EVALUATIONS = 4 * MAX_STEPS
#: Accepted --angle (deg) and --duration (s) (equal to the library's ANGLE_RANGE_DEG, DURATION_RANGE_S, tested).
ANGLE_RANGE_DEG = (1e-6, 360.0)
DURATION_RANGE_S = (1e-6, 10.0)
#: solve_ivp methods (equal to those :func:`eomopt.analysis.simulate.simulate` accepts, tested).
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "simulate", help="simulate a motion: force, torque and length histories, residual rotation",
        description="Integrate I dω/dt = G F with the forces of a formulation re-solved at every step, "
                    "for a constant angular acceleration from rest (default 10° in 0.1 s).",
    )
    p.add_argument("--problem", default=None, help="problem file or bundled name (default kim2020)")
    p.add_argument("--motion", default=None, help="primitive motion (adduction, depression, ...)")
    p.add_argument("--torque-axis", default=None, metavar="X,Y,Z", help="any torque axis instead of a motion")
    p.add_argument("--muscles", default=None, metavar="SO,IR,...", help="muscles allowed to pull (default all)")
    p.add_argument("--formulation", default="l2", help="formulation (default l2; nnls for sets that cannot balance)")
    p.add_argument("--solver", default=None,
                   help="solver name (default: exact where the exact engine takes the formulation, else per "
                        "formulation; see 'eomopt solve --list')")
    p.add_argument("--angle", type=float, default=None, metavar="DEG",
                   help=f"angle reached from rest at the end (deg, default 10; {ANGLE_RANGE_DEG[0]:g} to "
                        f"{ANGLE_RANGE_DEG[1]:g})")
    p.add_argument("--accel", type=float, default=None, metavar="RAD_S2",
                   help="angular acceleration instead of --angle (rad/s²; the angle ½ α t² it reaches is bounded "
                        "like --angle)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help=f"simulated time (s, default 0.1; with --profile saccade the saccade's duration; "
                        f"{DURATION_RANGE_S[0]:g} to {DURATION_RANGE_S[1]:g})")
    p.add_argument("--profile", choices=("constant", "saccade"), default="constant",
                   help="constant: the paper's constant acceleration (default); saccade: a human saccade of "
                        "amplitude --angle from the main sequence (peak velocity 213, 352, 455 °/s at 5°, 15°, 30°)")
    p.add_argument("--load", choices=("inertial", "orbital"), default=None,
                   help="inertial: the motion alone (default); orbital: the motion against the orbit's tissues, "
                        "k_p θ + k_c |θ|² θ + k_v ω with the problem's [orbit] (or the OpenSim model's) gains")
    p.add_argument("--start", default=None, metavar="YAW,PITCH,ROLL", help=f"start orientation, Fick angles (deg); {FICK_RULE}")
    p.add_argument("--orbital-load", action="store_true",
                   help="the same as --load orbital: muscles also overcome the orbital load k_p θ + k_c |θ|² θ + k_v ω "
                        "(docs/conventions.md §5; a model read from OpenSim brings its own gains)")
    p.add_argument("--hill", action="store_true", help="Hill force bounds at every step")
    p.add_argument("--freeze-geometry", action="store_true", help="keep the moment matrix of the start orientation")
    p.add_argument("--steps", type=int, default=None, metavar="N",
                   help=f"fixed-step RK4 with N steps (at most {MAX_STEPS:,}; each step costs 4 solves, about "
                        "10 ms with Clarabel)")
    p.add_argument("--max-step", type=float, default=None, metavar="S",
                   help=f"largest adaptive step (s; duration / S at most {MAX_STEPS:,})")
    p.add_argument("--rtol", type=float, default=None,
                   help=f"relative tolerance of the adaptive integrator (default 1e-9; a run stops with exit 2 "
                        f"after {MAX_RHS_EVALUATIONS:,} force solves)")
    p.add_argument("--method", default="RK45", choices=METHODS,
                   help="solve_ivp method (default RK45; Radau or BDF for the stiff case of an unbalanced "
                        "set with --orbital-load)")
    p.add_argument("--output", default=None, metavar="DIR", help="write the CSV, the figure and the summary here")
    p.add_argument("--sto", default=None, metavar="FILE.sto",
                   help="also write the history as an OpenSim storage file (tensions N, activations F/F0, lengths m)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress (by default a run longer than 2 s shows a bar on a terminal, a log line "
                        "every 10 s otherwise, with an estimate of the time left)")
    return p


def _parse_start(text):
    """``--start YAW,PITCH,ROLL``: three finite Fick angles (deg), or None."""
    if text is None:
        return None
    from eomopt.mechanics.orientation import parse_orientation

    return parse_orientation(text, "--start")


def _parse_axis(text):
    """``--torque-axis X,Y,Z``: three finite numbers, not all zero."""
    import math

    try:
        axis = [float(p) for p in str(text).split(",")]
    except ValueError:
        axis = []
    if len(axis) != 3 or not all(math.isfinite(a) for a in axis) or not any(axis):
        raise InputError(f"--torque-axis expects 3 finite numbers X,Y,Z, not all zero, got {text!r}")
    return axis


def format_summary(summary: dict) -> str:
    """The summary as aligned text lines."""
    s = summary
    top = max(abs(f) for f in s["final_forces_N"].values())
    forces = ", ".join(f"{m} {f * 1e3:.4f}" for m, f in s["final_forces_N"].items() if abs(f) > 1e-6 * top)
    profile = (f"saccade (peak {s['peak_velocity_deg_s']:.0f} °/s, {s['motion_duration_s'] * 1e3:.1f} ms), "
               if s.get("profile") == "saccade" else "")
    lines = [
        f"problem {s['problem']}, {s['motion']} by {s['muscles']}, {profile}formulation {s['formulation']} "
        f"({s['solver']}), hill {'on' if s['hill'] else 'off'}, orbital load {'on' if s['orbital_load'] else 'off'}"
        + (", geometry frozen" if s["freeze_geometry"] else ""),
        f"target          {s['target_angle_deg']:.6g} deg in {s['duration_s']:.6g} s "
        f"(α = {s['accel_rad_s2']:.6g} rad/s², I α = {s['target_torque_Nm']:.4g} N·m)",
        f"final angle     {s['final_angle_deg']:.6f} deg about the motion axis (error {s['angle_error_deg']:+.3g} deg)",
        f"off-axis        {s['off_axis_deg']:.6f} deg: {s['off_axis_words']} "
        f"(x {s['off_axis_x_deg']:+.4f}, y {s['off_axis_y_deg']:+.4f}, z {s['off_axis_z_deg']:+.4f} deg)",
        f"final Fick      yaw {s['final_yaw_deg']:+.4f}, pitch {s['final_pitch_deg']:+.4f}, "
        f"roll {s['final_roll_deg']:+.4f} deg",
        f"final forces    {forces or 'none'} (mN)",
        f"max |G F - T|   {s['max_residual_Nm']:.3g} N·m",
        f"steps           {s['integrator']}; {s['solves']} solves"
        + (f" ({s['fallback_solves']} by the nnls fallback)" if s["fallback_solves"] else "")
        + f", statuses {s['statuses']}, {s['wall_time_s']:.2f} s",
    ]
    return "\n".join(lines)


def _write_json(obj, path: Path):
    """Write JSON atomically."""
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def run(args) -> int:
    if args.motion is None and args.torque_axis is None:
        raise InputError("give --motion M (or --torque-axis X,Y,Z)")
    if args.output is not None:
        check_outputs(dirs=[args.output])
    check_outputs(args.sto, what="--sto")
    check_positive_int(args.steps, "--steps", maximum=MAX_STEPS)
    check_number(args.duration, "--duration", unit="(s)", positive=True, within=DURATION_RANGE_S)
    check_number(args.max_step, "--max-step", unit="(s)", positive=True)
    duration = 0.1 if args.duration is None else args.duration
    if args.max_step is not None and duration / args.max_step > MAX_STEPS:
        raise InputError(f"--max-step {args.max_step:g}: {duration / args.max_step:.3g} steps over "
                         f"{duration:g} s, more than {MAX_STEPS:,}; give a larger step")
    if args.orbital_load and args.load == "inertial":
        raise InputError("--orbital-load contradicts --load inertial; give one of them")
    if args.profile == "saccade" and args.accel is not None:
        raise InputError("--profile saccade: a saccade's acceleration follows from its amplitude; give --angle, "
                         "not --accel")
    check_number(args.angle, "--angle", unit="(deg)", positive=True, within=ANGLE_RANGE_DEG)
    check_number(args.accel, "--accel", unit="(rad/s²)", positive=True)
    if args.accel is not None:
        import math

        reached = math.degrees(0.5 * args.accel * duration**2)
        if not ANGLE_RANGE_DEG[0] <= reached <= ANGLE_RANGE_DEG[1]:
            raise InputError(f"--accel {args.accel:g}: reaches {reached:.3g} deg in {duration:g} s; expected "
                             f"an angle ½ α t² from {ANGLE_RANGE_DEG[0]:g} to {ANGLE_RANGE_DEG[1]:g} deg")
    if not args.formulation.strip():
        raise InputError("--formulation '': no formulation given (default l2)")
    if args.solver is not None and not args.solver.strip():
        raise InputError("--solver '': no solver given; see 'eomopt solve --list' for the installed ones")
    check_number(args.rtol, "--rtol", positive=True)
    model = load_problem_arg(args.problem)
    if args.torque_axis is not None:
        _parse_axis(args.torque_axis)
    if args.motion is not None:
        from eomopt.mechanics.motions import motion_axis

        with naming("--motion", args.motion):
            motion_axis(args.motion)
    if args.muscles is not None:
        from eomopt.model.muscles import parse_muscles

        with naming("--muscles", args.muscles):
            if not args.muscles.strip(" ,+"):
                raise InputError("no muscle given; name one or more of LR, MR, SR, IR, SO, IO")
            parse_muscles(args.muscles)
    with naming("--start", args.start):
        start = _parse_start(args.start)

    from eomopt.analysis.simulate import output_names, planned_label, simulate
    from eomopt.errors import FormulationError, SolverNotFoundError

    with naming("--formulation", args.formulation, FormulationError):
        names = output_names(planned_label(model, motion=args.motion, muscles=args.muscles,
                                           formulation=args.formulation))
    out = None if args.output is None else Path(args.output)
    check_distinct_outputs(*(("--output", None if out is None else out / name) for name in names.values()),
                           ("--sto", args.sto))

    kwargs = {}
    if args.rtol is not None:
        kwargs["rtol"] = args.rtol
        kwargs["atol"] = args.rtol * 1e-3  # the default ratio atol / rtol
    with naming("--formulation", args.formulation, FormulationError), \
            naming("--solver", args.solver, SolverNotFoundError):
        result = simulate(
            model, motion=args.motion, torque_axis=args.torque_axis,
            angle_deg=args.angle, accel=args.accel, duration_s=args.duration, formulation=args.formulation,
            solver=args.solver, muscles=args.muscles, hill=args.hill, orbital_load=args.orbital_load,
            load=args.load, profile=args.profile,
            start=start, max_step=args.max_step, n_steps=args.steps, freeze_geometry=args.freeze_geometry,
            method=args.method, progress=False if args.no_progress else None, **kwargs,
        )
    print(format_summary(result.summary))
    if args.output:
        from eomopt.report.figures import simulation_figure

        out.mkdir(parents=True, exist_ok=True)
        names = output_names(result.label)
        csv = result.write_csv(out / names["csv"])
        png = simulation_figure(result, out / names["png"])
        summary_path = out / names["summary"]
        _write_json(result.summary, summary_path)
        print(f"wrote {csv}, {png} and {summary_path}")
    if args.sto:
        from eomopt.report.sto import simulation_sto

        simulation_sto(result, model, args.sto)
        print(f"wrote {args.sto}")
    return 0

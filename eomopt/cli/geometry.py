"""``eomopt geometry``: path lengths, moment arms and wrap state of the six muscles at one orientation."""

from __future__ import annotations

import argparse


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "geometry", help="path lengths, moment arms and wrap state of each muscle at an orientation",
        description="Print (and write) each muscle's path length, its moment arms −∂l/∂(yaw, pitch, roll) about "
                    "the Fick coordinates (OpenSim's computeMomentArm convention), its moment about the world "
                    "axes and its wrap state (tangent point, arc start, direction of pull).",
    )
    p.add_argument("--problem", default=None, help="problem file (.toml or .osim) or bundled name (default kim2020)")
    p.add_argument("--orientation", default=None, metavar="YAW,PITCH,ROLL", help="Fick angles (deg), default 0,0,0")
    p.add_argument("--output", default=None, metavar="FILE.csv", help="write one row per muscle (geometry table)")
    return p


def geometry_rows(model, orientation) -> list[dict]:
    """Rows of the geometry table (eomopt.tables.GEOMETRY) for one model and orientation."""
    from eomopt.mechanics.paths import batch_geometry
    from eomopt.model.muscles import MUSCLES

    geo = batch_geometry(model, [orientation])
    yaw, pitch, roll = orientation.fick()
    rows = []
    for i, m in enumerate(MUSCLES):
        row = {"problem": model.name, "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll),
               "muscle": m, "length_m": float(geo.lengths[0, i]),
               "moment_arm_yaw_m": float(geo.moment_arms[0, 0, i]), "moment_arm_pitch_m": float(geo.moment_arms[0, 1, i]),
               "moment_arm_roll_m": float(geo.moment_arms[0, 2, i]), "wrapping": bool(geo.wrapping[0, i]),
               "wrap_radius_m": float(geo.radii[i])}
        for k, a in enumerate("xyz"):
            row[f"arm_{a}_m"] = float(geo.arms[0, k, i])
            row[f"tangent_{a}_m"] = float(geo.tangent_points[0, i, k])
            row[f"arc_start_{a}_m"] = float(geo.arc_starts[0, i, k])
            row[f"direction_{a}"] = float(geo.directions[0, i, k])
        rows.append(row)
    return rows


def run(args) -> int:
    from eomopt.cli.common import check_outputs, load_problem_arg

    check_outputs(args.output)
    model = load_problem_arg(args.problem)  # before scipy is imported: bad input answers at once

    from eomopt.files import write_csv
    from eomopt.mechanics.orientation import parse_orientation
    from eomopt.tables import GEOMETRY

    orientation = parse_orientation(args.orientation)
    frame = GEOMETRY.frame(geometry_rows(model, orientation))
    yaw, pitch, roll = orientation.fick()
    print(f"problem {model.name}, orientation (yaw, pitch, roll) = ({yaw:.6g}, {pitch:.6g}, {roll:.6g}) deg, "
          f"wrap mode {model.wrap_mode}" + (" (a left eye, mirrored)" if model.mirrored else ""))
    print(f"{'muscle':6} {'length mm':>10} {'yaw mm':>9} {'pitch mm':>9} {'roll mm':>9} {'wraps':>6} "
          f"{'radius mm':>9}   moment arms −∂l/∂angle per rad")
    for r in frame.itertuples(index=False):
        print(f"{r.muscle:6} {r.length_m * 1e3:10.4f} {r.moment_arm_yaw_m * 1e3:9.4f} {r.moment_arm_pitch_m * 1e3:9.4f} "
              f"{r.moment_arm_roll_m * 1e3:9.4f} {'yes' if r.wrapping else 'no':>6} {r.wrap_radius_m * 1e3:9.4f}")
    if args.output:
        write_csv(GEOMETRY.validate(frame), args.output)
        print(f"wrote {len(frame)} rows to {args.output}")
    return 0

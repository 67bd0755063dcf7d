"""``eomopt convert``: write an OpenSim model as an eomopt problem file (TOML) to edit and diff."""

from __future__ import annotations

import argparse


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "convert", help="convert an OpenSim model (.osim) into a problem file (.toml)",
        description="Read an OpenSim .osim model (3.x or 4.x format; no OpenSim needed) and write the equivalent "
                    "eomopt problem file: loading it gives the same lengths, moment arms and forces. Elements "
                    "eomopt does not model are listed with -v. A left eye is mirrored into the right-eye frame "
                    "and flagged.",
    )
    p.add_argument("model", metavar="MODEL.osim", help="the OpenSim model, or a bundled name (upat-v1, upat-v4)")
    p.add_argument("--output", required=True, metavar="PROBLEM.toml", help="problem file to write")
    p.add_argument("--eye", choices=("right", "left"), default=None,
                   help="which eye, when the model has muscles on both (default: the one with muscles; right)")
    return p


def run(args) -> int:
    from eomopt.cli.common import check_outputs
    from eomopt.errors import InputError, ProblemError
    from eomopt.model.problem_file import dump_problem, resolve_problem

    check_outputs(args.output)
    try:
        path = resolve_problem(args.model)  # before the reader (and scipy) is imported
    except ProblemError as exc:
        raise InputError(f"MODEL.osim {args.model!r}: {exc.reason}") from None

    from eomopt.model.osim import FICK_AXES, read_osim

    imported = read_osim(path, eye=args.eye)
    path = dump_problem(imported.model, args.output)
    names = ", ".join(f"{file} → {code}" for code, file in imported.muscle_names.items())
    coords = ", ".join(f"{axis} = {'+' if s > 0 else '−'}{c}" for (axis, _, _), (c, s)
                       in zip(FICK_AXES, imported.coordinates))
    print(f"{imported.file}: OpenSim model {imported.model_name} (document version {imported.document_version}), "
          f"{imported.eye} eye{' (mirrored into the right-eye frame)' if imported.model.mirrored else ''}")
    print(f"  muscles: {names}")
    print(f"  coordinates: {coords}")
    print(f"  {len(imported.ignored)} elements ignored (run with -v to list them)")
    print(f"wrote {path}")
    return 0

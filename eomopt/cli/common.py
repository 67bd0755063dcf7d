"""Command-line arguments shared by several commands."""

from __future__ import annotations

from eomopt.mechanics.fick import FICK_RULE


def add_case_arguments(p, *, muscles: bool = True):
    """Arguments shared by the commands that set up a torque target at one orientation."""
    p.add_argument("--problem", default=None, help="problem file or bundled name (default problems/kim2020.toml)")
    target = p.add_mutually_exclusive_group()
    target.add_argument("--motion", default=None, help="primitive motion, comma-separated list, or 'all'")
    target.add_argument("--torque", default=None, metavar="TX,TY,TZ", help="torque vector (N·m)")
    p.add_argument("--magnitude", type=float, default=None, metavar="NM",
                   help="torque magnitude (N·m); default I·α for 10° in 0.1 s")
    p.add_argument("--orientation", default=None, metavar="YAW,PITCH,ROLL", help=f"Fick angles (deg), default 0,0,0; {FICK_RULE}")
    if muscles:
        p.add_argument("--muscles", default=None, metavar="LR,MR,...", help="muscles allowed to pull (default all)")
    p.add_argument("--hill", action="store_true", help="apply Hill force bounds at the orientation")

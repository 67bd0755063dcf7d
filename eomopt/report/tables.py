"""Readable console tables of solve results (files are written by :mod:`eomopt.files`).

The forces shown are the paper's scaled variable F of Eq. 5 (mN); the physical tension is
λ F in the default ``moment`` strength mode (columns ``tension_*_N`` of the CSV).
"""

from __future__ import annotations

import pandas as pd

from eomopt.model.muscles import MUSCLES


def forces_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Readable view: case, status, forces in mN, residual, support."""
    view = pd.DataFrame({
        "motion": frame["motion"],
        "formulation": frame["formulation"],
        "solver": frame["solver"],
        "status": frame["status"],
    })
    for m in MUSCLES:
        # round, then add 0.0, so that -1e-17 prints as 0.0000 rather than -0.0000
        view[f"{m} mN"] = (frame[f"force_{m}_N"] * 1e3).map(lambda v: f"{round(v, 4) + 0.0:9.4f}")
    view["|GF-T|/|T|"] = frame["residual_rel"].map(lambda v: f"{v:.1e}")
    view["support"] = frame["support"]
    return view


def print_forces_table(frame: pd.DataFrame, stream) -> None:
    """Print :func:`forces_table` of ``frame`` to ``stream``."""
    if frame.empty:
        print("(no cases)", file=stream)
        return
    first = frame.iloc[0]
    print(f"problem {first['problem']}, orientation (yaw, pitch, roll) = "
          f"({first['yaw_deg']:.6g}, {first['pitch_deg']:.6g}, {first['roll_deg']:.6g}) deg, "
          f"hill bounds {'on' if first['hill'] else 'off'}, muscles {first['muscles']}", file=stream)
    print("forces F of Eq. 5 in mN (tension = λ·F in moment strength mode; tensions in the CSV)", file=stream)
    print(forces_table(frame).to_string(index=False), file=stream)
    if "exceeds_f0" in frame and frame["exceeds_f0"].any():
        over = frame[frame["exceeds_f0"]]
        print(f"warning: {len(over)} case(s) need a tension above the muscle's F0 (status unchanged): "
              + ", ".join(f"{r['motion']} {r['formulation']}" for _, r in over.iterrows()), file=stream)

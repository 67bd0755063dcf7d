"""Write OpenSim's StaticOptimization tensions of UPAT v4 holding gaze to problems/opensim/reference/.

    .venv/bin/pip install opensim && .venv/bin/python tools/opensim_static_optimization.py

The file is the stored reference eomopt's ``physiological`` formulation is compared with
(eomopt.analysis.physiology_opensim; reports/physiology.md); its first line names the
OpenSim version that wrote it.
"""

from eomopt.analysis.physiology_opensim import REFERENCE, write_reference

if __name__ == "__main__":
    print(f"wrote {write_reference(REFERENCE)}")

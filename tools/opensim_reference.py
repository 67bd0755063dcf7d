"""Write OpenSim's lengths and moment arms of the bundled UPAT models to problems/opensim/reference/.

    .venv/bin/pip install opensim && .venv/bin/python tools/opensim_reference.py

The file is the stored reference that ``eomopt reproduce`` compares eomopt with when the
``opensim`` package is not installed (eomopt.report.opensim_agreement); its first line
names the OpenSim version that wrote it.
"""

from eomopt.report.opensim_agreement import REFERENCE, write_reference

if __name__ == "__main__":
    print(f"wrote {write_reference(REFERENCE)}")

"""Sweeps: many cases from one TOML spec, one tidy CSV (see :mod:`.spec` and :mod:`.runner`).

>>> from eomopt.analysis.sweep import load_spec, run_sweep
>>> run = run_sweep(load_spec("problems/sweeps/example.toml"), "out/example.csv")  # doctest: +SKIP
"""

from eomopt.analysis.sweep.cases import Case, case_keys, expand
from eomopt.analysis.sweep.runner import SweepRun, SweepSchema, run_sweep, timing_path
from eomopt.analysis.sweep.spec import SweepSpec, load_spec, spec_from_dict

__all__ = ["Case", "SweepRun", "SweepSchema", "SweepSpec", "case_keys", "expand", "load_spec", "run_sweep",
           "spec_from_dict", "timing_path"]

"""Sweeps: many cases from one TOML spec, one tidy CSV (see :mod:`.spec` and :mod:`.runner`).

>>> from eomopt.analysis.sweep import load_spec, run_sweep
>>> run = run_sweep(load_spec("problems/sweeps/example.toml"), "out/example.csv")  # doctest: +SKIP

The names below are imported on first use (PEP 562), so that reading a spec does not
import the solvers.
"""

import importlib

_EXPORTS = {
    "Case": "cases", "case_keys": "cases", "expand": "cases",
    "SweepRun": "runner", "SweepSchema": "runner", "run_sweep": "runner", "timing_path": "checkpoints",
    "SweepSpec": "spec", "load_spec": "spec", "spec_from_dict": "spec",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))

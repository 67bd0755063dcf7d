"""The bundled problem files and sweep specs, shipped as the package data of ``eomopt.problems``.

This folder stays at the top level of the repository; pyproject.toml and setup.py map it
into the package as ``eomopt.problems`` (``*.toml``, ``sweeps/*.toml``, ``opensim/*``), and
:data:`eomopt.model.problem_file.PROBLEMS_DIR` finds it through ``importlib.resources``.
"""

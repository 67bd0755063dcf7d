"""Only the package list lives here (everything else is in pyproject.toml).

pyproject.toml cannot combine a package search with an extra package whose folder lies
elsewhere: ``eomopt.problems`` is the top-level ``problems/`` folder (see package-dir there).
"""

from setuptools import find_packages, setup

setup(packages=[*find_packages(include=["eomopt", "eomopt.*"]), "eomopt.problems"])

"""Where the bundled problems are, and their names (no file is read here).

Below :mod:`eomopt.model.problem_file` and :mod:`eomopt.model.osim`, which both need the
names, so that neither imports the other to get them.
"""

from __future__ import annotations

import os
from pathlib import Path


def _bundled_dir() -> Path:
    """The folder of the bundled problems: the package data ``eomopt.problems`` (importlib.resources).

    A wheel carries it as ``eomopt/problems/``; an editable install maps the repository's
    top-level ``problems/`` onto that name. A plain checkout on ``sys.path`` (no install)
    falls back to the top-level folder itself.
    """
    from importlib import resources

    try:
        return Path(str(resources.files("eomopt.problems")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "problems"


#: Folder of the bundled problem files (and of the bundled sweep specs, in ``sweeps/``).
PROBLEMS_DIR: Path = _bundled_dir()
#: The paper's data set (Kim, Imran & Yi 2020, Table 2), signed.
DEFAULT_PROBLEM: Path = PROBLEMS_DIR / "kim2020.toml"

#: Bundled OpenSim models: name → file under :data:`PROBLEMS_DIR`.
BUNDLED_OSIM = {
    "upat-v1": "opensim/UPAT_Eye_Model_Passive_Pulleys_v1.osim",
    "upat-v4": "opensim/UPAT_Eye_Model_Passive_Pulleys_v4.osim",
}


def bundled_problems() -> list[str]:
    """Names of the bundled problems: the TOML files of :data:`PROBLEMS_DIR`, then the OpenSim models."""
    return sorted(p.stem for p in PROBLEMS_DIR.glob("*.toml")) + list(BUNDLED_OSIM)


def bundled_name(path: str | os.PathLike) -> str | None:
    """The bundled name of a problem file (``kim2020``, ``upat-v1``), or None if it is not bundled."""
    try:
        resolved = Path(path).resolve()
    except OSError:
        return None
    for name, rel in BUNDLED_OSIM.items():
        if resolved == (PROBLEMS_DIR / rel).resolve():
            return name
    if resolved.parent == PROBLEMS_DIR.resolve() and resolved.suffix == ".toml":
        return resolved.stem
    return None

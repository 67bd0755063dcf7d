"""Which problem file, and which exact bytes of it, a model or a table row comes from.

Every solve, search and simulation row carries ``problem_path`` and ``problem_sha256``
(the SHA-256 of the file's bytes), so that an edited copy of ``kim2020.toml`` is never
reported as ``kim2020``. A bundled file is shown relative to the package root
(``problems/kim2020.toml``) so that tables written on different machines agree byte for
byte; any other file as its path.

A model changed in memory after loading (a flipped pulley, a perturbed anatomy) no
longer is its file: :func:`problem_source` then returns empty strings rather than the
file's name and hash.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from eomopt.errors import EomoptError
from eomopt.model.eye import EyeModel
from eomopt.model.problem_file import PROBLEMS_DIR, load_problem, resolve_problem


@dataclass(frozen=True)
class ProblemSource:
    """A problem file and the SHA-256 of its bytes; both empty for a model built in memory."""

    path: str = ""
    sha256: str = ""

    def row(self) -> dict:
        """``{"problem_path": ..., "problem_sha256": ...}`` for a table row."""
        return {"problem_path": self.path, "problem_sha256": self.sha256}


#: (resolved path, SHA-256) → the model that file loads to (the bytes are hashed at every
#: call, a few kB, so an edit is always seen; only the parsing is cached).
_MODELS: dict[tuple[str, str], EyeModel] = {}


def _shown(path: Path) -> str:
    """Bundled files relative to the package root, others as given."""
    try:
        return Path(path).resolve().relative_to(PROBLEMS_DIR.parent.resolve()).as_posix()
    except ValueError:
        return str(path)


def _source(path: Path) -> ProblemSource:
    return ProblemSource(_shown(path), hashlib.sha256(Path(path).read_bytes()).hexdigest())


def file_source(spec: str | os.PathLike) -> ProblemSource:
    """The source of a problem file or bundled name (see :func:`resolve_problem`)."""
    return _source(resolve_problem(spec))


def problem_source(model: EyeModel) -> ProblemSource:
    """The file a model was loaded from, if the model still equals that file's content.

    Returns an empty :class:`ProblemSource` for a model without a file, or one changed
    after loading (its fields differ from a fresh load of the file), or whose file has
    gone.
    """
    if not model.source:
        return ProblemSource()
    path = Path(model.source)
    if not path.is_file():
        return ProblemSource()
    try:
        source = _source(path)
        key = (str(path.resolve()), source.sha256)
        if key not in _MODELS:
            _MODELS[key] = load_problem(path)
            while len(_MODELS) > 64:
                _MODELS.pop(next(iter(_MODELS)))
    except (OSError, EomoptError):  # the file changed into something that no longer loads
        return ProblemSource()
    return source if _MODELS[key] == model else ProblemSource()

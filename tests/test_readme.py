"""The README runs as written: every shell command and Python snippet it shows.

Commands come from fenced ``bash`` / ``sh`` / ``shell`` blocks (one command per line, ``\\``
continuations joined, comment lines dropped) and from inline code starting with
``.venv/bin/`` with arguments; snippets from fenced ``python`` blocks. They run with ``bash -c`` (and
``.venv/bin/python``) in a scratch folder holding a copy of ``problems/`` and a symbolic
link ``.venv`` to the environment running the tests, so that what they write (``out/``,
``reports/``, ``forces.csv``) lands there.

Not run by default (the ids and the reasons are in :data:`NOT_RUN`): the two set-up
commands (``.ci/run`` runs them on a fresh machine; here they would reinstall the
environment running the tests), the long runs (``reproduce``, the full gaze-field sweep,
the dask LocalCluster), which run with ``EOMOPT_SLOW=1``, and ``reproduce --full``
(about an hour on two cores), which is never run by a test.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
SLOW = os.environ.get("EOMOPT_SLOW") == "1"

_FENCE = re.compile(r"^```[ \t]*([A-Za-z]+)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
_SHELLS = {"bash", "sh", "shell", "console"}


def shell_commands(text: str) -> list[str]:
    """Every command of the fenced shell blocks and of inline ``.venv/bin/...`` code, in order."""
    out = []
    for lang, body in _FENCE.findall(text):
        if lang.lower() not in _SHELLS:
            continue
        body = re.sub(r"[ \t]*\\\n\s*", " ", body)
        for line in body.splitlines():
            line = line.strip()
            if line.startswith("$ "):
                line = line[2:]
            if line and not line.startswith("#"):
                out.append(line)
    prose = _FENCE.sub("", text)
    out += [m.strip() for m in re.findall(r"`(\.venv/bin/\S+ [^`\n]+)`", prose)]  # a program with arguments
    return list(dict.fromkeys(out))


def python_snippets(text: str) -> list[str]:
    """The body of every fenced ``python`` block."""
    return [body for lang, body in _FENCE.findall(text) if lang.lower() in ("python", "py")]


#: (pattern, kind, reason) for the commands not run by default; kind "slow" runs with EOMOPT_SLOW=1.
NOT_RUN = [
    (r"^python3 -m venv ", "setup", "a set-up command: .ci/run runs it on a fresh machine; here it would reinstall "
                                    "the environment running the tests"),
    (r"eomopt reproduce --full\b", "never", "1000 anatomies per problem and every solver on the gaze field: about an "
                                            "hour on two cores"),
    (r"eomopt reproduce\s*$", "slow", "the main job, 2-4 minutes on two cores"),
    (r"eomopt sweep gaze-field\b", "slow", "the full gaze field (13 x 13 gazes, 6 motions, 63 subsets): ~2 minutes"),
    (r"--executor dask", "slow", "starts a dask LocalCluster (~30 s)"),
]


def _classify(command: str):
    for pattern, kind, reason in NOT_RUN:
        if re.search(pattern, command):
            return kind, reason
    return "run", ""


COMMANDS = shell_commands(README)
SNIPPETS = python_snippets(README)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder where the README's commands can write; .venv points at this environment."""
    if not (Path(sys.prefix) / "bin" / "eomopt").exists():
        pytest.skip(f"no eomopt script in {sys.prefix}/bin: the tests do not run from the installed environment")
    folder = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "problems", folder / "problems", ignore=shutil.ignore_patterns("__pycache__"))
    (folder / ".venv").symlink_to(sys.prefix)
    return folder


def _run(command: str, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", command], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def test_extractor_finds_the_commands_and_snippets():
    """The README's main commands and its Python snippet are found (the extractor is not silently empty)."""
    assert any(c.startswith(".venv/bin/eomopt solve") for c in COMMANDS)
    assert any(c.startswith(".venv/bin/eomopt sweep") for c in COMMANDS)
    assert any("pytest" in c for c in COMMANDS) and SNIPPETS
    assert shell_commands("x\n```bash\n# c\n.venv/bin/eomopt a \\\n  --b 1   # d\n```\n`.venv/bin/eomopt c`\n") == \
        [".venv/bin/eomopt a --b 1   # d", ".venv/bin/eomopt c"]


def test_readme_commands_do_not_use_a_bare_eomopt():
    """No command in a fenced shell block starts with a bare `eomopt` (it is not on PATH after the set-up)."""
    bare = [c for c in COMMANDS if re.match(r"^(eomopt|pytest|python)\b", c)]
    assert not bare, f"use .venv/bin/...: {bare}"


@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_runs_as_written(command, scratch):
    """The README command exits 0 when run as written from the repository root after the set-up."""
    kind, reason = _classify(command)
    if kind in ("setup", "never") or (kind == "slow" and not SLOW):
        pytest.skip(reason + ("" if kind != "slow" else "; run with EOMOPT_SLOW=1"))
    proc = _run(command, scratch)
    assert proc.returncode == 0, f"{command}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"


@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_readme_python_snippet_runs_as_written(index, scratch):
    """The README's Python snippet runs with .venv/bin/python without an error."""
    path = scratch / f"snippet_{index}.py"
    path.write_text(SNIPPETS[index], encoding="utf-8")
    proc = subprocess.run([str(scratch / ".venv" / "bin" / "python"), path.name], cwd=scratch, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]

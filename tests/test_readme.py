"""The README runs as written: every shell command and Python snippet it shows.

Commands come from fenced ``bash`` / ``sh`` / ``shell`` blocks (one command per line, ``\\``
continuations joined, comment lines dropped) and from inline code starting with
``.venv/bin/`` with arguments; snippets from fenced ``python`` blocks. They run with ``bash -c`` (and
``.venv/bin/python``) in a scratch folder holding a copy of ``problems/`` and a symbolic
link ``.venv`` to the environment running the tests, so that what they write (``out/``,
``reports/``, ``forces.csv``) lands there.

The ``.venv/bin/eomopt ...`` commands without shell syntax run in two processes (:data:`BATCHES`),
one after the other in each, through the console script's own entry point
(``eomopt.cli.main:main``, what ``.venv/bin/eomopt`` calls) and with each command's exit code,
output and traceback recorded: a command per process would spend most of its time starting Python
and importing the solvers. One of them (:data:`LITERAL`) also runs through ``bash`` as written, so
the script itself is checked; every other command (shell syntax, the slow ones) runs through ``bash``.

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

#: Tokens that make a command need a shell (and so run through bash, not in a batch).
_SHELL_SYNTAX = {"&&", "||", "|", ";", "&", ">", ">>", "<", "(", ")", "$(", "`"}


def eomopt_argv(command: str) -> list[str] | None:
    """The arguments of a plain ``.venv/bin/eomopt ...`` command (a trailing comment dropped), or None when the
    command is something else or uses shell syntax (operators, redirections, variables, globs)."""
    import shlex

    lexer = shlex.shlex(command, posix=True, punctuation_chars=True)
    lexer.whitespace_split, lexer.commenters = True, "#"
    try:
        tokens = list(lexer)
    except ValueError:
        return None
    if not tokens or tokens[0] != ".venv/bin/eomopt" or any(t in _SHELL_SYNTAX or set(t) & set("$`*?~") for t in
                                                             tokens):
        return None
    return tokens[1:]


def _cost(argv: list[str]) -> float:
    """A rough CPU cost (s) of a README command, to split the batches evenly (measured once, 2026-12-20)."""
    text = " ".join(argv)
    for word, seconds in (("paper", 10.0), ("robustness", 7.0), ("sweeps/example", 5.0), ("simulate", 3.0)):
        if word in text:
            return seconds
    return 1.5


#: The commands run by default that a batch runs (README order); the rest run through bash.
BATCHED = [c for c in COMMANDS if _classify(c)[0] == "run" and eomopt_argv(c) is not None]
#: The batched command also run through bash as written (a cheap one): the console script is checked too.
LITERAL = next((c for c in BATCHED if "--list" in c), BATCHED[0] if BATCHED else None)


def _batches(commands: list[str], n: int = 2) -> list[list[str]]:
    """``commands`` split into ``n`` batches of about equal cost (each batch in README order)."""
    loads, parts = [0.0] * n, [[] for _ in range(n)]
    for c in sorted(commands, key=lambda c: -_cost(eomopt_argv(c))):
        k = loads.index(min(loads))
        loads[k] += _cost(eomopt_argv(c))
        parts[k].append(c)
    return [sorted(p, key=commands.index) for p in parts if p]


BATCHES = _batches(BATCHED)

#: Runs each argument list (JSON, argv[1]) with eomopt.cli.main.main in turn, its stdout and stderr (file
#: descriptors 1 and 2) in files of the folder argv[2]; writes [{"rc", "stdout", "stderr"}] to argv[2]/results.json.
_RUNNER = r"""
import json, logging, os, sys, traceback
from pathlib import Path
from eomopt.cli.main import main
folder = Path(sys.argv[2])
results = []
saved = os.dup(1), os.dup(2)
for k, argv in enumerate(json.loads(sys.argv[1])):
    out, err = folder / f"{k}.out", folder / f"{k}.err"
    with open(out, "wb") as fo, open(err, "wb") as fe:
        sys.stdout.flush(); sys.stderr.flush()
        os.dup2(fo.fileno(), 1); os.dup2(fe.fileno(), 2)
        logging.root.handlers.clear()  # each command configures logging afresh, as in its own process
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:
            traceback.print_exc()
            rc = 1
        sys.stdout.flush(); sys.stderr.flush()
        os.dup2(saved[0], 1); os.dup2(saved[1], 2)
    results.append({"rc": rc, "stdout": out.read_text(errors="replace")[-2000:],
                    "stderr": err.read_text(errors="replace")[-3000:]})
(folder / "results.json").write_text(json.dumps(results))
"""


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


def test_batched_commands_are_the_plain_eomopt_commands():
    """Every command run by default is in exactly one batch or runs through bash; the parser refuses shell syntax."""
    batched = [c for b in BATCHES for c in b]
    assert sorted(batched) == sorted(BATCHED) and len(set(batched)) == len(batched) and len(BATCHES) == 2
    assert eomopt_argv(".venv/bin/eomopt solve --list   # note") == ["solve", "--list"]
    assert eomopt_argv(".venv/bin/eomopt solve --orientation=-20,0,0") == ["solve", "--orientation=-20,0,0"]
    for command in (".venv/bin/eomopt solve > f", ".venv/bin/eomopt a && ls", ".venv/bin/eomopt a | head",
                    ".venv/bin/eomopt a $HOME", ".venv/bin/python x.py", ".venv/bin/eomopt a *.csv"):
        assert eomopt_argv(command) is None, command


@pytest.mark.parametrize("batch", range(len(BATCHES)), ids=lambda k: f"batch{k}")
def test_readme_commands_run_as_written(batch, scratch, tmp_path):
    """Each README command of the batch exits 0 (run by the console script's entry point, from the scratch folder,
    one after the other in one process)."""
    commands = BATCHES[batch]
    import json

    proc = subprocess.run([str(scratch / ".venv" / "bin" / "python"), "-c", _RUNNER,
                           json.dumps([eomopt_argv(c) for c in commands]), str(tmp_path)], cwd=scratch,
                          capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text())
    failed = [f"{c}\n{r['stdout']}\n{r['stderr']}" for c, r in zip(commands, results) if r["rc"] != 0]
    assert len(results) == len(commands) and not failed, "\n\n".join(failed)


def test_batch_runner_reports_a_failing_command(scratch, tmp_path):
    """The batch runner records a command's non-zero exit code and its message, and goes on with the next."""
    import json

    argv = [["solve", "--motion", "nowhere"], ["solve", "--list"]]
    proc = subprocess.run([str(scratch / ".venv" / "bin" / "python"), "-c", _RUNNER, json.dumps(argv), str(tmp_path)],
                          cwd=scratch, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    bad, good = json.loads((tmp_path / "results.json").read_text())
    assert bad["rc"] == 2 and "nowhere" in bad["stderr"] and good["rc"] == 0 and good["stdout"]


@pytest.mark.parametrize("command", [c for c in COMMANDS if c not in BATCHED or c == LITERAL])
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

"""The repository stands alone: no document, problem file or --help text points outside it."""

from pathlib import Path

import pytest

from eomopt.cli.main import COMMANDS, build_parser

ROOT = Path(__file__).resolve().parents[1]
#: Names of the workspace folder beside the repository and of its data document, which a user's
#: clone does not have. Assembled, so that this file does not itself name a path outside the
#: repository.
_SIBLING = "/".join(("..", "sha" + "red"))
OUTSIDE = (_SIBLING, "sha" + "red/data", "eye-geometry" + ".md")


def _texts():
    for path in [ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("problems/**/*.toml"),
                 *ROOT.glob("problems/**/README.md")]:
        yield path.relative_to(ROOT).as_posix(), path.read_text(encoding="utf-8")


@pytest.mark.parametrize("name, text", list(_texts()), ids=lambda v: v if len(v) < 60 else "")
def test_documents_do_not_point_outside_the_repository(name, text):
    """README, docs and problem files name no file outside the repository (the workspace folder beside it)."""
    assert not [n for n in OUTSIDE if n in text], name


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_help_does_not_point_outside_the_repository(command, capsys):
    """eomopt --help and every sub-command's --help point to docs/conventions.md, never outside the repository."""
    parser = build_parser()
    with pytest.raises(SystemExit):
        parser.parse_args(["--help"] if command is None else [command, "--help"])
    out = capsys.readouterr().out
    assert not [n for n in OUTSIDE if n in out]


def test_conventions_document_is_shipped():
    """The conventions the README and --help refer to are in the repository."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/conventions.md" in readme and (ROOT / "docs" / "conventions.md").is_file()

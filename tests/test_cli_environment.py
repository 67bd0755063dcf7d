"""The command line's environment: matplotlib's folders on a read-only HOME."""

from __future__ import annotations

import os

from eomopt.cli import main as cli_main


def test_unwritable_matplotlib_folder_gets_a_temporary_one(tmp_path, monkeypatch):
    """With no usable ~/.config/matplotlib, the CLI sets MPLCONFIGDIR to a temporary folder (matplotlib stays quiet)."""
    blocker = tmp_path / "home"
    blocker.write_text("a file, so no folder can be created below it")
    monkeypatch.delenv("MPLCONFIGDIR", raising=False)
    monkeypatch.delenv("XDG_CONFIG_HOME", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(blocker))
    folder = cli_main.matplotlib_config_dir()
    assert folder is not None and os.environ["MPLCONFIGDIR"] == folder and os.path.isdir(folder)


def test_writable_matplotlib_folder_is_left_alone(tmp_path, monkeypatch):
    """With a writable HOME (or MPLCONFIGDIR given) the environment is not changed."""
    monkeypatch.delenv("MPLCONFIGDIR", raising=False)
    monkeypatch.delenv("XDG_CONFIG_HOME", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert cli_main.matplotlib_config_dir() is None and "MPLCONFIGDIR" not in os.environ
    monkeypatch.setenv("MPLCONFIGDIR", "/nonexistent/given")
    assert cli_main.matplotlib_config_dir() is None and os.environ["MPLCONFIGDIR"] == "/nonexistent/given"


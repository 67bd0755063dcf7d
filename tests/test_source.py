"""Tests of eomopt.model.source: the problem file and SHA-256 each row records."""

from __future__ import annotations

import hashlib
import shutil

from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem
from eomopt.model.source import file_source, problem_source


def test_bundled_file_is_shown_relative_with_its_hash():
    """A bundled problem is problems/NAME.toml with the SHA-256 of its bytes."""
    src = file_source("kim2020")
    assert src.path == "problems/kim2020.toml"
    assert src.sha256 == hashlib.sha256(DEFAULT_PROBLEM.read_bytes()).hexdigest()


def test_loaded_model_has_its_file_as_source(kim):
    """An unchanged loaded model reports its file and hash."""
    assert problem_source(kim) == file_source("kim2020")


def test_model_changed_in_memory_has_no_source(kim):
    """A model changed after loading (here a flipped pulley) is not reported as its file."""
    lr = kim.muscles[0]
    moved = kim.replace(muscles=(lr.moved(pulley=lr.pulley * [1, 1, -1]), *kim.muscles[1:]))
    assert problem_source(moved).row() == {"problem_path": "", "problem_sha256": ""}


def test_edited_copy_has_its_own_path_and_hash(tmp_path):
    """An edited copy of kim2020.toml keeps the name kim2020 but not the bundled path or hash."""
    copy = tmp_path / "kim2020.toml"
    shutil.copy(DEFAULT_PROBLEM, copy)
    copy.write_text(copy.read_text(encoding="utf-8").replace("mass = 7.5", "mass = 7.6"), encoding="utf-8")
    model = load_problem(copy)
    src = problem_source(model)
    assert model.name == "kim2020"
    assert src.path == str(copy) and src.sha256 == hashlib.sha256(copy.read_bytes()).hexdigest()
    assert src.sha256 != file_source("kim2020").sha256


def test_file_edited_after_loading_no_longer_vouches_for_the_model(tmp_path):
    """Editing the file after loading makes the (old) model's source empty."""
    copy = tmp_path / "p.toml"
    shutil.copy(DEFAULT_PROBLEM, copy)
    model = load_problem(copy)
    copy.write_text(copy.read_text(encoding="utf-8").replace("mass = 7.5", "mass = 7.6"), encoding="utf-8")
    assert problem_source(model).path == ""

"""The one way outputs are written: complete or not at all, an existing output replaced only with force, and an
old output never left hidden when its replacement fails."""

from __future__ import annotations

import os

import pytest

from workbench.errors import WorkbenchError
from workbench.files import atomic_output, check_out, install, partial_path, write_text


def test_a_failed_write_leaves_nothing(tmp_path):
    out = tmp_path / "report.json"
    with pytest.raises(RuntimeError), atomic_output(out) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_a_folder_replaces_the_old_one_only_once_complete(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(RuntimeError), atomic_output(out, folder=True) as tmp:
        (tmp / "new.txt").write_text("new")
        assert (out / "old.txt").read_text() == "old"  # still there while the new one is written
        raise RuntimeError("interrupted")
    assert [p.name for p in tmp_path.iterdir()] == ["model"] and (out / "old.txt").read_text() == "old"
    with atomic_output(out, folder=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert [p.name for p in out.iterdir()] == ["new.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["model"]  # no .old- or .partial- left behind


def test_install_puts_the_old_folder_back_when_the_rename_fails(tmp_path, monkeypatch):
    out = tmp_path / "model"
    out.mkdir()
    (out / "old.txt").write_text("old")
    tmp = partial_path(out)
    tmp.mkdir()
    real = os.rename

    def fail_second(src, dst):
        if str(src) == str(tmp):
            raise OSError("disk full")
        real(src, dst)

    monkeypatch.setattr(os, "rename", fail_second)
    with pytest.raises(OSError):
        install(tmp, out)
    assert (out / "old.txt").read_text() == "old"
    assert not any(p.name.startswith(".model.old") for p in tmp_path.iterdir())


def test_check_out(tmp_path):
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(WorkbenchError, match="already exists"):
        check_out(tmp_path / "f.txt", False)
    check_out(tmp_path / "f.txt", True)
    with pytest.raises(WorkbenchError, match="output folder does not exist"):
        check_out(tmp_path / "nowhere" / "f.txt", True)
    with pytest.raises(WorkbenchError, match="is a directory"):
        check_out(tmp_path, True, file=True)
    with pytest.raises(WorkbenchError, match="not a workbench model"):
        check_out(tmp_path, True, replaceable=lambda p: (p / "model.json").is_file(), what="model")
    write_text(tmp_path / "f.txt", "y")
    assert (tmp_path / "f.txt").read_text() == "y"

"""The library reports through `logging`; the command prints those reports on stderr as its own lines, and `-q`
and `-v` move the level: today's output by default, less with -q, nothing left behind for the next call."""

from __future__ import annotations

import logging

from tests.cli_helpers import invoke


def test_training_progress_is_on_stderr_and_minus_q_leaves_it_out(known_datasets, prefs_file, tmp_path):
    argv = ["train", *known_datasets, "--preferences", prefs_file, "--epochs", "1"]
    loud = invoke(*argv, "--out", tmp_path / "a")
    assert loud.returncode == 0, loud.stderr
    epochs = [line for line in loud.stderr.splitlines() if " epoch " in line]
    assert [line.split()[0] for line in epochs] == ["f_vis", "f_pro", "u_vis", "u_pro"]  # one epoch each
    assert "triplet_acc_vis" in loud.stdout
    quiet = invoke("-q", *argv, "--out", tmp_path / "b")
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout.replace(str(tmp_path / "b"), "M") == loud.stdout.replace(str(tmp_path / "a"), "M")
    assert (tmp_path / "a/model.safetensors").read_bytes() == (tmp_path / "b/model.safetensors").read_bytes()


def test_a_library_note_reaches_stderr_unless_minus_qq(tmp_path, monkeypatch):
    """A library logger's warning (what `ingest` and `merge` note) is printed as is; -qq silences it."""
    from workbench.cli import data

    def cmd_info(args):  # `workbench info`, as a library call that logs
        logging.getLogger("workbench.datasets").warning("workbench: note: a library's note")
        logging.getLogger("workbench.datasets").debug("workbench: a debug line")
        return 0

    cmd_info.__doc__ = data.cmd_info.__doc__
    logger = logging.getLogger("workbench")
    before = logger.level, list(logger.handlers)
    monkeypatch.setattr(data, "cmd_info", cmd_info)  # the parser is built anew by each main()
    assert invoke("info", tmp_path).stderr == "workbench: note: a library's note\n"
    assert invoke("-v", "info", tmp_path).stderr == "workbench: note: a library's note\nworkbench: a debug line\n"
    assert invoke("-q", "info", tmp_path).stderr == "workbench: note: a library's note\n"
    assert invoke("-qq", "info", tmp_path).stderr == ""
    assert invoke("--quiet", "--quiet", "info", tmp_path).stderr == ""
    assert (logger.level, logger.handlers) == before  # each call's handler and level are gone after it

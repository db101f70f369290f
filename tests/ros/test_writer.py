"""RecordingWriter builds under the shared partial name and installs on close; an abort leaves nothing."""

from __future__ import annotations

import pytest

from workbench.files import partial_path
from workbench.ros.reader import open_recording
from workbench.ros.writer import FORMATS, RecordingWriter, sidecar_path

from .test_reader import T0, sample


def _write_some(writer: RecordingWriter) -> None:
    for topic, typename, t, value in sample()[:5]:
        writer.write(topic, typename, t, value)


@pytest.mark.parametrize("fmt", FORMATS)
def test_built_under_the_partial_name_and_installed_on_close(tmp_path, fmt):
    path = tmp_path / ("rec.bag" if fmt == "bag" else "rec.mcap")
    with RecordingWriter(path, fmt) as writer:
        writer.add_metadata("run", {"terrain": "grass"})
        _write_some(writer)
        assert partial_path(path).exists() and not path.exists()
    expected = {path.name} | ({sidecar_path(path).name} if fmt == "bag" else set())
    assert {p.name for p in tmp_path.iterdir()} == expected
    with open_recording(path) as rec:
        assert rec.metadata == {"run": {"terrain": "grass"}} and rec.start_ns == T0


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_exception_inside_the_writer_leaves_nothing(tmp_path, fmt):
    path = tmp_path / ("rec.bag" if fmt == "bag" else "rec.mcap")
    with pytest.raises(RuntimeError, match="stop"):
        with RecordingWriter(path, fmt) as writer:
            _write_some(writer)
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []


def test_a_stale_partial_file_is_replaced(tmp_path):
    path = tmp_path / "rec.bag"
    partial_path(path).write_bytes(b"left over by a killed run")
    with RecordingWriter(path, "bag") as writer:
        _write_some(writer)
    assert {p.name for p in tmp_path.iterdir()} == {path.name, sidecar_path(path).name}


def test_a_failure_while_closing_leaves_nothing(tmp_path, monkeypatch):
    path = tmp_path / "rec.bag"
    monkeypatch.setattr(RecordingWriter, "_sidecar", lambda self: {"not json": {1, 2}})
    with pytest.raises(TypeError):
        with RecordingWriter(path, "bag") as writer:
            _write_some(writer)
    assert list(tmp_path.iterdir()) == []

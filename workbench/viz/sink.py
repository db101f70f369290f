"""A rerun recording written to a temporary path and renamed into place when complete, or a spawned viewer."""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr

from ..errors import WorkbenchError


class RrdSink:
    """Owns one RecordingStream: `close()` finishes the file and renames it; `abort()` leaves nothing behind."""

    def __init__(self, path: str | Path | None, application_id: str, blueprint=None, spawn: bool = False):
        os.environ.setdefault("RERUN_ANALYTICS", "false")  # nothing may reach the network
        self.path = Path(path) if path is not None else None
        self.rec = rr.RecordingStream(application_id)
        self.tmp = None
        if self.path is not None:
            self.tmp = self.path.with_name(f".{self.path.name}.partial")
            self.rec.save(self.tmp, default_blueprint=blueprint)
        elif spawn:
            try:
                self.rec.spawn(default_blueprint=blueprint)
            except Exception as e:  # no viewer installed or no display: say so in one line
                raise WorkbenchError(f"could not spawn the rerun viewer: {e}") from None
        else:
            raise WorkbenchError("give --out FILE.rrd or --spawn")

    def close(self) -> int:
        """Finish the recording; the size written in bytes (0 for a spawned viewer)."""
        self.rec.flush()
        self.rec.disconnect()
        if self.tmp is None:
            return 0
        self.tmp.replace(self.path)
        return self.path.stat().st_size

    def abort(self) -> None:
        try:
            self.rec.disconnect()
        finally:
            if self.tmp is not None:
                self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> "RrdSink":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None:
            self.abort()

"""A rerun recording written to a temporary path and renamed into place when complete (`workbench.files`), or a
spawned viewer; on our own timelines only."""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from ..errors import WorkbenchError
from ..files import install, library_write_error, partial_path, remove

# The review's timeline: the recording's capture stamps. Not "log_time": that is rerun's own automatic timeline (the
# wall-clock moment of each log call), which would put the review's frames years from the recording's plots.
CAPTURE_TIME = "capture_time"


class RrdSink:
    """Owns one RecordingStream: `close()` finishes the file and renames it; `abort()` leaves nothing behind."""

    def __init__(self, path: str | Path | None, application_id: str, blueprint: rrb.Blueprint | None = None, *,
                 spawn: bool = False):
        os.environ.setdefault("RERUN_ANALYTICS", "false")  # nothing may reach the network
        self.path = Path(path) if path is not None else None
        self.rec = rr.RecordingStream(application_id)
        # Every entity is logged at times we set; rerun's automatic timelines would only add wall-clock noise.
        self.rec.set_log_time_enabled(False)
        self.rec.set_log_tick_enabled(False)
        self.tmp = partial_path(self.path) if self.path is not None else None
        if self.tmp is not None:
            try:
                self.rec.save(self.tmp, default_blueprint=blueprint)
            except (OSError, RuntimeError) as e:  # rerun's own errors are RuntimeErrors quoting the OS's
                self.rec.memory_recording().drain_as_bytes()  # what it held for the file, dropped without a warning
                self.rec.disconnect()
                remove(self.tmp)
                raise self._write_error(e) from None
        elif spawn:
            try:
                self.rec.spawn(default_blueprint=blueprint)
            except (OSError, RuntimeError) as e:  # no viewer installed or no display: say so in one line
                raise WorkbenchError(f"could not spawn the rerun viewer: {e}") from None
        else:
            raise WorkbenchError("give --out FILE.rrd or --spawn")

    def close(self) -> int:
        """Finish the recording; the size written in bytes (0 for a spawned viewer)."""
        try:
            self.rec.flush()
            self.rec.disconnect()
            if self.path is None or self.tmp is None:
                return 0
            install(self.tmp, self.path)
        except (OSError, RuntimeError) as e:
            if self.tmp is None:
                raise
            remove(self.tmp)
            raise self._write_error(e) from None
        return self.path.stat().st_size

    def _write_error(self, e: OSError | RuntimeError) -> WorkbenchError:
        assert self.path is not None
        return library_write_error(e, self.path)

    def abort(self) -> None:
        try:
            self.rec.disconnect()
        except (OSError, RuntimeError):
            pass  # what it still held could not be written (a full disk); the file is deleted anyway
        finally:
            if self.tmp is not None:
                remove(self.tmp)

    def __enter__(self) -> RrdSink:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        if exc_type is not None:
            self.abort()

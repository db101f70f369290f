"""onnxruntime, imported only when used (an optional dependency): a CPU session of a graph, or a one-line error
naming the install that brings it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import WorkbenchError

INSTALL_HINT = "pip install 'workbench[onnx]'"


def require_onnx() -> None:
    """Both packages export and the onnx backend use (the exporter writes through onnx; the graphs run in onnxruntime),
    or a one-line error naming the install."""
    try:
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    except ImportError as e:
        raise WorkbenchError(f"{e.name} is not installed: {INSTALL_HINT}") from None


def session(graph: bytes | str | Path, threads: int = 0) -> Any:
    """An onnxruntime CPU session of an ONNX graph (bytes or a file); `threads` 0: onnxruntime's default."""
    try:
        import onnxruntime as ort
    except ImportError:
        raise WorkbenchError(f"onnxruntime is not installed: {INSTALL_HINT}") from None
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    # No busy-waiting between runs: onnxruntime's pool threads otherwise spin after each call, on the cores that the
    # rest of a closed-loop step (render, warp, planning) and the other walks need.
    opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    opts.log_severity_level = 3  # errors only: its warnings about unused initialisers are noise here
    return ort.InferenceSession(graph if isinstance(graph, bytes) else str(graph), opts,
                                providers=["CPUExecutionProvider"])

"""Running the `workbench` command as a user does, and the one-line-error contract every mistake must meet."""

from __future__ import annotations

import subprocess
import sys


def run(*argv, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workbench", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout)


def one_line_error(res: subprocess.CompletedProcess, *fragments: str) -> str:
    """Non-zero exit, no traceback, exactly one line on stderr holding every fragment; returns that line."""
    assert res.returncode != 0, res.stdout + res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, res.stderr
    for frag in fragments:
        assert frag in lines[0], lines[0]
    return lines[0]

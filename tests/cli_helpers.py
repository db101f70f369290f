"""Running the `workbench` command as a user does, and the one-line-error contract every mistake must meet."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
import traceback
import warnings

from workbench.cli import main


def run(*argv, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workbench", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout)


def invoke(*argv) -> subprocess.CompletedProcess:
    """What `run` returns, from main(argv) in this process: for the mistakes, whose command stops before any work,
    where a fresh interpreter would spend its 3-9 s (on 2 cores) importing torch. Every test module that uses it
    still runs its command once through `run`, as a user does. Kept as a child's pipes would keep them: what is
    printed through sys.stdout and sys.stderr and what libraries write to file descriptors 1 and 2; a warning as
    the interpreter's default filters show it; an exception main() lets out as its traceback and exit status 1."""
    out, err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryFile() as fd_out, tempfile.TemporaryFile() as fd_err:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        os.dup2(fd_out.fileno(), 1)
        os.dup2(fd_err.fileno(), 2)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                    warnings.catch_warnings(record=True) as caught:
                warnings.resetwarnings()  # the interpreter's defaults, not pytest's: these are the ones it shows
                warnings.simplefilter("default")
                for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                    warnings.simplefilter("ignore", category)
                try:
                    raise SystemExit(main([str(a) for a in argv]))  # as `python -m workbench` ends
                except SystemExit as e:  # also argparse's usage errors and --help; a text is printed, status 1
                    code = e.code if isinstance(e.code, int) else 0 if e.code is None else 1
                    if isinstance(e.code, str):
                        print(e.code, file=err)
                except Exception:
                    traceback.print_exc(file=err)
                    code = 1
                for w in caught:
                    err.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line))
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
        fd_out.seek(0)
        fd_err.seek(0)
        stdout = out.getvalue() + fd_out.read().decode(errors="replace")
        stderr = err.getvalue() + fd_err.read().decode(errors="replace")
    return subprocess.CompletedProcess(["workbench", *map(str, argv)], code, stdout, stderr)


def one_line_error(res: subprocess.CompletedProcess, *fragments: str) -> str:
    """Non-zero exit, no traceback, exactly one line on stderr holding every fragment; returns that line."""
    assert res.returncode != 0, res.stdout + res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, res.stderr
    for frag in fragments:
        assert frag in lines[0], lines[0]
    return lines[0]


def error_with_topics(res: subprocess.CompletedProcess, fragments: list[str], topics: list[str],
                      max_len: int | None = 300) -> str:
    """A missing-topic error: non-zero exit, no traceback, the error's line (at most `max_len` characters) holding
    every fragment, then one line `  topics present: ...` holding every topic; returns the error's line."""
    assert res.returncode != 0, res.stdout + res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 2 and lines[1].startswith("  topics present: "), res.stderr
    assert max_len is None or len(lines[0]) <= max_len, lines[0]
    for frag in fragments:
        assert frag in lines[0], lines[0]
    for topic in topics:
        assert f"{topic} (" in lines[1], lines[1]
    return lines[0]

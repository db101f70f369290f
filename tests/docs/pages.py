"""Running a documentation page as a newcomer would: its `sh` blocks' `workbench` commands (and `mkdir -p`) one
after another, its `toml title="PATH"` blocks written to PATH, its `python` blocks in one namespace, in a folder
beside the sample logs. A `bash` block holds commands too long for the tests: they are parsed by the command's
parser, not run."""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from collections.abc import Callable
from pathlib import Path

from workbench.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
TUTORIALS = DOCS / "tutorials"
FENCE = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```", re.S | re.M)


def blocks(page: Path) -> list[tuple[str, str, str]]:
    """(language, the fence's attributes, body) of every fenced block of a page, in order."""
    return [(m.group(1), m.group(2).strip(), m.group(3)) for m in FENCE.finditer(page.read_text(encoding="utf-8"))]


def commands(body: str) -> list[list[str]]:
    """The commands of a shell block: continuation lines joined, comments dropped, each split as a shell does."""
    joined = re.sub(r"\\\n\s*", " ", body)
    out = []
    for line in joined.splitlines():
        argv = shlex.split(line, comments=True)
        if argv:
            assert argv[0] in ("workbench", "mkdir"), f"a runnable block runs workbench commands only, not: {line}"
            out.append(argv[1:] if argv[0] == "workbench" else argv)
    return out


def parse_only(argv: list[str]) -> None:
    """The command line must be one the parser takes (an option renamed or removed fails here)."""
    with contextlib.redirect_stderr(io.StringIO()) as err:
        try:
            build_parser().parse_args(argv)
        except SystemExit as e:
            raise AssertionError(f"workbench {shlex.join(argv)}: {err.getvalue().strip()}") from e


def run_page(page: Path, workdir: Path, *, stand_in: Callable[[list[str]], bool] | None = None,
             namespace: dict | None = None) -> list[tuple[list[str], str]]:
    """Run every block of `page` in `workdir` (the current directory must already be it). `stand_in(argv)` may
    provide a command's outputs itself (returning True) instead of running it. Returns each command run with its
    stdout."""
    ran = []
    for language, attrs, body in blocks(page):
        if language == "toml" and (title := re.search(r'title="([^"]+)"', attrs)):
            path = workdir / title.group(1)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(body, encoding="utf-8")
        elif language == "sh":
            for argv in commands(body):
                if argv[0] == "mkdir":  # mkdir -p DIR...: the outputs' folder
                    assert argv[1] == "-p", argv
                    for folder in argv[2:]:
                        (workdir / folder).mkdir(parents=True, exist_ok=True)
                    continue
                if stand_in is not None and stand_in(argv):
                    continue
                out = io.StringIO()
                with contextlib.redirect_stdout(out):
                    code = main(argv)
                assert code == 0, f"{page.name}: workbench {shlex.join(argv)} exited {code}:\n{out.getvalue()}"
                ran.append((argv, out.getvalue()))
        elif language == "bash":
            for argv in commands(body):
                parse_only(argv)
        elif language == "python":
            assert namespace is not None, f"{page.name} has python blocks"
            exec(compile(body, f"{page.name} (python block)", "exec"), namespace)
    return ran


def link_samples(workdir: Path) -> None:
    """The sample logs and examples beside the working folder, as in the repository's root."""
    for name in ("recordings", "examples"):
        (workdir / name).symlink_to(ROOT / name)

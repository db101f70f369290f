"""Write the docs' generated reference pages from the code, so that they cannot drift from it: every subcommand's
options from the argparse parser (docs/reference/cli.md) and every configuration setting, with its default and the
comment beside its field, from the configuration dataclasses (docs/reference/config.md). `make docs` runs it before
mkdocs; `--check` exits 1, naming the page, where a committed page is not what the code makes now."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import inspect
import io
import sys
import tokenize
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from workbench.cli import build_parser  # noqa: E402

PAGES = {"cli": ROOT / "docs/reference/cli.md", "config": ROOT / "docs/reference/config.md"}

# (title, how a user sets it, the dataclass): each is rendered with the dataclasses nested in it, as TOML tables.
CONFIGS = [
    ("simulate", "`workbench simulate --config FILE.toml` (command-line flags win over the file)",
     "workbench.sim.simulate:SimConfig"),
    ("ingest", "`workbench ingest --topics FILE.toml`; `[robot]` also alone in `--robot FILE.toml`",
     "workbench.ingest.config:IngestConfig"),
    ("train", "`workbench train`'s flags (`--epochs`, `--seed`, `--device`); recorded in `model.json`",
     "workbench.models.training:TrainConfig"),
    ("adapt", "`workbench adapt`'s flags (`--threshold`, `--rule`, `--balance`, ...); recorded in the report",
     "workbench.adapt.pipeline:AdaptConfig"),
    ("planner", "the closed-loop evaluation and `workbench review`'s plans: the DWA planner",
     "workbench.plan.dwa:PlannerConfig"),
    ("planner: bird's-eye view", "the BEV projector the cost maps are made in", "workbench.plan.bev:BevConfig"),
    ("planner: cost map", "the cost map of a BEV frame", "workbench.plan.costmap:CostMapConfig"),
]


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _code(text: str) -> str:
    text = _cell(text)
    return f"`` {text} ``" if "`" in text else f"`{text}`"


# --- the command line ---------------------------------------------------------------------------------------------

def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _help_of(parser: argparse.ArgumentParser, name: str) -> str:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                if choice.dest == name:
                    return choice.help or ""
    return ""


def option_names(action: argparse.Action) -> list[str]:
    """The spellings of an option (its flags), or a positional argument's name."""
    return list(action.option_strings) or [action.metavar if isinstance(action.metavar, str) else action.dest]


def _default(action: argparse.Action) -> str:
    if action.option_strings and action.nargs == 0 or action.default in (None, argparse.SUPPRESS):
        return ""
    return _code(repr(action.default) if not isinstance(action.default, str) else action.default)


def _options(parser: argparse.ArgumentParser) -> list[str]:
    """The table of a parser's options and positional arguments."""
    out = ["| option | default | what it does |", "|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
            continue
        names = ", ".join(_code(n) for n in option_names(action))
        if action.option_strings and action.nargs != 0 and action.metavar is not None:
            names += f" {_code(str(action.metavar))}"
        elif action.choices:
            names += " {" + ", ".join(_code(str(c)) for c in action.choices) + "}"
        out.append(f"| {names} | {_default(action)} | {_cell(action.help or '')} |")
    return out


def cli_page() -> str:
    root = build_parser()
    out = ["# Command-line reference", "",
           "Generated from the command's argparse parser by `scripts/gen_reference.py` (`make docs`): every subcommand",
           "and every option, as `workbench COMMAND --help` prints them. What each command does and writes is on its",
           "page under [Commands](../commands/index.md).", "",
           "Every command also takes `-h/--help`.", "",
           "## Global options", "",
           "Given before the command (`workbench -q train ...`): they set how much of the library's log",
           "(`logging`, one logger per package: `workbench.ingest`, ...) the command prints on stderr.", "",
           *_options(root), ""]
    for name, sub in _subparsers(root).items():
        out += [f"## `workbench {name}`", "", _cell(_help_of(root, name) or sub.description or ""), "",
                "```text", sub.format_usage().strip().removeprefix("usage: "), "```", "", *_options(sub), ""]
    return "\n".join(out)


# --- the configuration --------------------------------------------------------------------------------------------

def _resolve(spec: str) -> type:
    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


@cache
def _comments(path: str) -> dict[int, str]:
    """Line number -> the comment on that line, for a source file."""
    with open(path, encoding="utf-8") as f:
        tokens = tokenize.generate_tokens(io.StringIO(f.read()).readline)
        return {t.start[0]: t.string.lstrip("#").strip() for t in tokens if t.type == tokenize.COMMENT}


def field_comments(cls: type) -> dict[str, str]:
    """Each field's comment: the comment lines right above it, then the one at the end of its line."""
    path = inspect.getsourcefile(cls)
    assert path is not None
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    node = next(n for n in ast.walk(tree) if isinstance(n, ast.ClassDef) and n.name == cls.__name__)
    comments = _comments(path)
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    found: dict[str, str] = {}
    for stmt in node.body:
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            above: list[str] = []
            line = stmt.lineno - 1
            while line >= 1 and lines[line - 1].strip().startswith("#"):
                above.insert(0, comments.get(line, ""))
                line -= 1
            trailing = comments.get(stmt.end_lineno or stmt.lineno, "")
            found[stmt.target.id] = " ".join(p for p in [*above, trailing] if p)
    return found


def _value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "none (see the comment)"
    if isinstance(value, str):
        return _code(f'"{value}"')
    if isinstance(value, tuple | list):
        return _code("[" + ", ".join(_value(v).strip("`") for v in value) + "]")
    return _code(repr(value))


def _default_of(f: dataclasses.Field) -> object:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def config_fields(cls: type, prefix: str = "") -> list[tuple[str, type, list[tuple[str, str, object, str]]]]:
    """(TOML table, dataclass, its plain fields as (name, type, default, comment)) for `cls` and every dataclass
    nested in it, depth first."""
    comments = field_comments(cls)
    plain: list[tuple[str, str, object, str]] = []
    nested: list[tuple[str, type, list]] = []
    for f in dataclasses.fields(cls):
        default = _default_of(f)
        if dataclasses.is_dataclass(default) and not isinstance(default, type):
            note = comments.get(f.name, "")
            for table, sub, rows in config_fields(type(default), f"{prefix}{f.name}."):
                nested.append((table, sub, rows if table != f"{prefix}{f.name}" or not note else
                               [("", "", dataclasses.MISSING, note), *rows]))
            continue
        plain.append((f.name, str(f.type), default, comments.get(f.name, "")))
    return [(prefix.rstrip("."), cls, plain), *nested]


def config_page() -> str:
    out = ["# Configuration reference", "",
           "Generated from the configuration dataclasses by `scripts/gen_reference.py` (`make docs`): every setting,",
           "its type, its default (the paper's value where the paper gives one) and the comment beside its field in",
           "the code. A TOML file's tables are the nested dataclasses (`[rig]`, `[sampling]`, ...); a key the",
           "dataclass does not have is a one-line error naming the file and the setting.", ""]
    for title, how, spec in CONFIGS:
        cls = _resolve(spec)
        out += [f"## {title}", "", f"`{cls.__module__}.{cls.__qualname__}`, set by {how}.", ""]
        for table, sub, rows in config_fields(cls):
            if table:
                out += [f"### `[{table}]` ({sub.__name__})", ""]
            out += ["| setting | type | default | meaning |", "|---|---|---|---|"]
            for name, kind, default, comment in rows:
                if not name:  # the comment on the nested table's own field
                    out.insert(len(out) - 2, _cell(comment) + "\n")
                    continue
                shown = "required" if default is dataclasses.MISSING else _value(default)
                out.append(f"| `{name}` | {_code(kind)} | {shown} | {_cell(comment)} |")
            out.append("")
    return "\n".join(out)


def pages() -> dict[str, str]:
    return {"cli": cli_page() + "\n", "config": config_page() + "\n"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the pages on disk instead of writing them")
    args = ap.parse_args(argv)
    stale = []
    for name, text in pages().items():
        path = PAGES[name]
        if args.check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                stale.append(path)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
    for path in stale:
        print(f"{path.relative_to(ROOT)}: out of date; run `make docs` (or python scripts/gen_reference.py)",
              file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())

"""The generated reference pages hold every command-line option and every configuration setting: the parser's
help and the dataclasses' fields are read here on their own and looked for in the pages."""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import sys
from pathlib import Path

import pytest

from workbench.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]


def _gen():
    spec = importlib.util.spec_from_file_location("gen_reference", ROOT / "scripts/gen_reference.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("gen_reference", module)
    spec.loader.exec_module(module)
    return module


gen = _gen()
PAGES = gen.pages()


def sections(page: str) -> dict[str, str]:
    """The page's `## ` sections by title."""
    parts = re.split(r"^## (.+)$", page, flags=re.M)
    return {title.strip(): body for title, body in zip(parts[1::2], parts[2::2])}


def subcommands():
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(action.choices)


@pytest.mark.parametrize("name", ["", *sorted(subcommands())])
def test_every_option_of_every_command_is_on_the_cli_page(name):
    section = sections(PAGES["cli"])[f"`workbench {name}`" if name else "Global options"]
    parser = subcommands()[name] if name else build_parser()
    help_text = parser.format_help()
    # an option's line in the help starts with its spellings: "  -o, --out OUT   what it does"
    invocations = [m.group(1) for m in re.finditer(r"^  (-\S.*?)(?:  |$)", help_text, flags=re.M)]
    options = {o for line in invocations for o in re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", line)}
    options -= {"-h", "--help"}
    assert options, help_text
    table = [line for line in section.splitlines() if line.startswith("| ")]
    for option in options:
        assert any(f"`{option}`" in line.split(" | ")[0] for line in table), (name, option)
    for action in parser._actions:  # and each one's help, as the parser has it
        if action.help and "-h" not in action.option_strings and action.dest != "command":
            assert " ".join(action.help.split()).replace("|", "\\|") in section, (name, action.dest)


def test_a_command_added_is_a_section_added():
    assert set(sections(PAGES["cli"])) == {"Global options", *(f"`workbench {name}`" for name in subcommands())}


def _all_fields(cls: type, prefix: str = "") -> list[tuple[str, str, object]]:
    """(table, field, default) of every plain field of `cls` and the dataclasses nested in it."""
    out = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else dataclasses.MISSING)
        if dataclasses.is_dataclass(default) and not isinstance(default, type):
            out += _all_fields(type(default), f"{prefix}{f.name}.")
        else:
            out.append((prefix.rstrip("."), f.name, default))
    return out


@pytest.mark.parametrize("title,how,spec", gen.CONFIGS, ids=[c[0] for c in gen.CONFIGS])
def test_every_setting_is_on_the_config_page_with_its_default(title, how, spec):
    module, name = spec.split(":")
    cls = getattr(importlib.import_module(module), name)
    section = sections(PAGES["config"])[title]
    tables = re.split(r"^### `\[(.+?)\]`.*$", section, flags=re.M)
    by_table = {"": tables[0], **dict(zip(tables[1::2], tables[2::2]))}
    fields = _all_fields(cls)
    assert len(fields) >= 3
    for table, field, default in fields:
        rows = [line for line in by_table[table].splitlines() if line.startswith(f"| `{field}` |")]
        assert len(rows) == 1, (table, field)
        shown = rows[0].split(" | ")[2]
        if isinstance(default, bool):
            assert shown == ("true" if default else "false"), (field, shown)
        elif isinstance(default, int | float) and not isinstance(default, bool):
            assert shown == f"`{default!r}`", (field, shown)
        elif isinstance(default, str):
            assert shown == f'`"{default}"`', (field, shown)
        elif default is dataclasses.MISSING:
            assert shown == "required"


def test_a_field_comment_is_its_meaning():
    page = PAGES["config"]
    # a trailing comment, and a comment block above its field, both as the code has them
    assert "| `spacing_m` | `float` | `0.1` | travelled distance between sample poses, m (the original code) |" in page
    assert re.search(r"\| `keep_familiar` \| `bool` \| true \| Retrain on the new logs' familiar samples too", page)


def test_check_names_a_stale_page(tmp_path, monkeypatch, capsys):
    stale = tmp_path / "cli.md"
    stale.write_text("# old\n")
    monkeypatch.setitem(gen.PAGES, "cli", stale)
    monkeypatch.setitem(gen.PAGES, "config", tmp_path / "config.md")
    monkeypatch.setattr(gen, "ROOT", tmp_path)
    assert gen.main(["--check"]) == 1
    assert "cli.md: out of date" in capsys.readouterr().err
    assert gen.main([]) == 0 and gen.main(["--check"]) == 0
    assert stale.read_text() == PAGES["cli"]

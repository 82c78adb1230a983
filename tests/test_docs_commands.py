"""The commands the README and docs/ show still exist: every ``gmpctl`` command line names a
real subcommand and only options that subcommand has, every ``python scripts/...`` or
``python benchmarks/...`` line names a file that exists and options its argument parser
defines, and every config, profile or pretrained bundle a command names is in the repo.
A renamed option or a deleted script then fails here instead of in a user's shell."""

from __future__ import annotations

import re
import shlex
from pathlib import Path
from typing import Any

import pytest
import typer
import typer.main

from gmpctl.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"```(?:bash|sh|console)?\n(.*?)```", re.S)
INLINE = re.compile(r"(?<!`)`((?:gmpctl|python (?:scripts|benchmarks)/)[^`]+)`(?!`)")
ENV = re.compile(r"^(?:[A-Z_]+=\S*\s+)+", re.M)  # `OMP_NUM_THREADS=1 python ...`
REPO_FILE = re.compile(r"^(configs/[\w.-]+\.toml|pretrained/[\w.-]+\.tar\.xz|scripts/[\w.-]+)$")


def _commands(text: str) -> list[str]:
    """Command lines of a Markdown page: lines of fenced blocks (continuations joined,
    comments cut) and inline code spans that start with a command."""
    out: list[str] = []
    for block in FENCE.findall(text):
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = ENV.sub("", re.sub(r"\s#\s.*$", "", line).strip())
            if line.startswith(("gmpctl ", "python scripts/", "python benchmarks/")):
                out.append(line)
    prose = FENCE.sub("", text)
    out += [" ".join(m.split()) for m in INLINE.findall(ENV.sub("", prose))]
    return out


def _tokens(line: str) -> list[str]:
    try:
        return shlex.split(line)
    except ValueError:  # an inline span cut short (an unbalanced quote): split on spaces
        return line.split()


def _option_names(command: Any) -> dict[str, bool]:
    """Each option name of ``command`` and whether it takes a value."""
    names = {"--help": False, "-h": False}
    for param in command.params:
        takes = not getattr(param, "is_flag", False) and not getattr(param, "count", False)
        names |= dict.fromkeys(param.opts, takes) | dict.fromkeys(param.secondary_opts, False)
    return names


ROOT_COMMAND = typer.main.get_command(app)


def _check_gmpctl(tokens: list[str]) -> list[str]:
    """Problems with one ``gmpctl ...`` command line (empty: none)."""
    command: Any = ROOT_COMMAND
    ctx = typer.Context(ROOT_COMMAND)
    options = _option_names(ROOT_COMMAND)
    path = ["gmpctl"]
    problems: list[str] = []
    rest = tokens[1:]
    skip = False
    for i, token in enumerate(rest):
        if REPO_FILE.match(token) and not (ROOT / token).exists():
            problems.append(f"{' '.join(path)}: {token} is not in the repo")
        if skip:  # the value of the option before
            skip = False
            continue
        if token in ("|", "||", "&&", ";", ">", "2>&1"):
            if token == "|" and i + 1 < len(rest) and not rest[i + 1].startswith("-"):
                break  # a shell pipe into another program
            continue
        if hasattr(command, "get_command") and not token.startswith("-"):
            if token == "..." or token.startswith("<"):
                break  # a placeholder for any subcommand
            names = token.replace("\\", "").split("|")  # `ls|show|check` in a table
            subs = [command.get_command(ctx, name) for name in names]
            if all(sub is not None for sub in subs):
                command, path = subs[0], [*path, names[0]]
                options = _option_names(subs[0])
                continue
            problems.append(f"{' '.join(path)}: no subcommand {token!r}")
            break
        if token.startswith("--"):
            name = token.split("=", 1)[0]
            if name not in options:
                problems.append(f"{' '.join(path)}: no option {name}")
            skip = "=" not in token and options.get(name, False)
    return problems


def _check_script(tokens: list[str]) -> list[str]:
    script = ROOT / tokens[1]
    if not script.is_file():
        return [f"{tokens[1]}: no such file"]
    source = script.read_text()
    problems = []
    for token in tokens[2:]:
        if token == "|":
            break
        if token.startswith("--"):
            name = token.split("=", 1)[0]
            if name != "--help" and f'"{name}"' not in source:
                problems.append(f"{tokens[1]}: no option {name}")
        elif REPO_FILE.match(token) and not (ROOT / token).exists():
            problems.append(f"{tokens[1]}: {token} is not in the repo")
    return problems


def _problems(page: Path) -> list[str]:
    problems = []
    for line in _commands(page.read_text()):
        tokens = _tokens(line)
        if tokens[0] == "gmpctl":
            found = _check_gmpctl(tokens)
        else:
            found = _check_script(tokens) if tokens[0] == "python" else []
        problems += [f"{page.name}: {p}   [{line[:90]}]" for p in found]
    return problems


@pytest.mark.parametrize("page", DOCS, ids=lambda p: p.name)
def test_every_command_a_page_shows_exists(page: Path) -> None:
    assert _commands(page.read_text()), f"{page.name}: no command found (the parser broke?)"
    problems = _problems(page)
    assert not problems, "\n".join(problems)


def test_the_check_catches_a_renamed_option_and_a_missing_script(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "```bash\ngmpctl train command:x --max-minutes 5 --no-such-flag\n"
        "gmpctl retarget data/mocap/*.bvh \\\n  --profile unitree_g1 --workerz 2\n"
        "gmpctl fly-to-the-moon\n"
        "python scripts/no_such_script.py --x\n"
        "python scripts/walk_check.py policy:a --robust 32 --nope\n"
        "gmpctl train command:x --config configs/no_such.toml\n```\n"
        "Inline: `gmpctl eval policy:a --metricz fid`.\n"
    )
    problems = _problems(page)
    for expected in (
        "no option --no-such-flag",
        "no option --workerz",
        "no subcommand 'fly-to-the-moon'",
        "no_such_script.py: no such file",
        "walk_check.py: no option --nope",
        "configs/no_such.toml is not in the repo",
        "no option --metricz",
    ):
        assert any(expected in p for p in problems), (expected, problems)
    assert len(problems) == 7, problems

"""The documented examples: every ``kinteach`` command line in the commands' ``--help`` texts,
the README and ``docs/*.md``, extracted so a test can run each as written.

- ``--help``: the indented lines after a line ending in ``Example:``/``Examples:`` (or
  ``Example, ...:``), up to a blank line; a line ending in ``\\`` continues on the next.
- Markdown: the lines of fenced ``sh``/``bash``/``console`` blocks, continuations joined.

Only lines whose first word is ``kinteach`` are examples (set-up lines such as ``pip install``
are what ``.ci/run`` does). A line whose comment says ``illustrative`` (``# illustrative``), or any
line after a help line saying ``Illustrative``, is not run: it names files the reader makes.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ILLUSTRATIVE = re.compile(r"illustrative", re.IGNORECASE)


@dataclass(frozen=True, slots=True)
class Example:
    """One command line and where it is documented (``source``: a file or ``kinteach X --help``)."""

    source: str
    line: str
    illustrative: bool


def _join(lines: list[str]) -> list[str]:
    out: list[str] = []
    buf = ""
    for raw in lines:
        s = raw.strip()
        if s.endswith("\\"):
            buf += s[:-1].rstrip() + " "
            continue
        out.append(buf + s)
        buf = ""
    if buf:
        out.append(buf.strip())
    return out


def _strip_comment(line: str) -> tuple[str, bool]:
    """The command without a trailing ``# comment`` (outside quotes), and whether the comment
    says illustrative."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i].rstrip(), bool(ILLUSTRATIVE.search(line[i:]))
    return line, False


def _examples(source: str, lines: list[str], illustrative: bool = False) -> Iterator[Example]:
    for joined in _join(lines):
        cmd, ill = _strip_comment(joined)
        if cmd.split()[:1] == ["kinteach"]:
            yield Example(source, cmd, illustrative or ill)


def help_examples(name: str, help_text: str) -> list[Example]:
    """The examples of one command's help text."""
    out: list[Example] = []
    lines = help_text.splitlines()
    i = 0
    while i < len(lines):
        if re.match(r"\s*Examples?\b.*:\s*$", lines[i]):
            block: list[str] = []
            i += 1
            while i < len(lines) and lines[i].strip():
                block.append(lines[i])
                i += 1
            ill = False
            for part in _split_illustrative(block):
                out.extend(_examples(f"kinteach {name} --help", part, ill))
                ill = True
        i += 1
    return out


def _split_illustrative(block: list[str]) -> list[list[str]]:
    parts: list[list[str]] = [[]]
    for line in block:
        if ILLUSTRATIVE.search(line) and not line.strip().startswith("kinteach"):
            parts.append([])
        else:
            parts[-1].append(line)
    return parts


def markdown_examples(path: Path) -> list[Example]:
    """The examples of a Markdown file's shell blocks."""
    out: list[Example] = []
    block: list[str] | None = None
    for line in path.read_text(encoding="utf-8").splitlines():
        fence = re.match(r"\s*```(\w*)", line)
        if fence and block is None:
            block = [] if fence.group(1) in ("sh", "bash", "console", "shell") else None
            if block is None and fence.group(1) not in ("sh", "bash", "console", "shell"):
                block = ["<skip>"]
        elif fence and block is not None:
            if block[:1] != ["<skip>"]:
                out.extend(_examples(str(path), block))
            block = None
        elif block is not None and block[:1] != ["<skip>"]:
            block.append(line)
    return out


def command_helps() -> Iterator[tuple[str, str]]:
    """``(command path, help text)`` of every command and subcommand of the CLI."""
    import click

    from kinteach.cli.main import cli

    ctx = click.Context(cli)

    def walk(cmd: click.Command, name: str) -> Iterator[tuple[str, str]]:
        yield name, cmd.help or ""
        if isinstance(cmd, click.Group):
            for sub in cmd.list_commands(ctx):
                sub_cmd = cmd.get_command(ctx, sub)
                if sub_cmd is not None:
                    yield from walk(sub_cmd, f"{name} {sub}".strip())

    yield from walk(cli, "")

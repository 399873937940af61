"""Options shared by several commands, defined once (the pip-tools idiom)."""

from __future__ import annotations

import contextlib
import json
import sys
import warnings
from collections.abc import Iterator, Mapping
from typing import Any

import click

force_option = click.option(
    "--force", is_flag=True, help="Overwrite the output file if it exists (default: refuse)."
)
json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON document on stdout instead of a table."
)


def output_option(help_text: str, required: bool = True):
    return click.option(
        "-o",
        "--output",
        "output",
        required=required,
        type=click.Path(dir_okay=False, allow_dash=True),
        help=help_text,
    )


def folder_output_option(help_text: str, dest: str = "out_dir"):
    """``-o/--output FOLDER`` (required), passed as ``dest``."""
    return click.option(
        "-o", "--output", dest, required=True, type=click.Path(file_okay=False), help=help_text
    )


def file_option(*decls: str, help_text: str):
    """An optional input or output file flag (``None`` when not given)."""
    return click.option(*decls, type=click.Path(dir_okay=False), default=None, help=help_text)


def method_option(help_text: str):
    """``--method continuous|duration``: how a primitive's trajectory is generated."""
    return click.option(
        "--method",
        type=click.Choice(["continuous", "duration"]),
        default="continuous",
        show_default=True,
        help=help_text,
    )


def say(message: str) -> None:
    """A human line on stderr."""
    click.echo(message, err=True)


def emit_json(doc: Mapping[str, Any]) -> None:
    """One JSON document on stdout."""
    sys.stdout.write(json.dumps(doc, sort_keys=True, indent=1, allow_nan=False) + "\n")
    sys.stdout.flush()


@contextlib.contextmanager
def incomplete_logs() -> Iterator[dict[str, bool]]:
    """Collect the ``RunLogWarning``s of the block (a truncated or interrupted run log read
    as a demo): each becomes a "kinteach: warning:" line on stderr, and the yielded dict's
    ``truncated`` is True when one of the logs had no end (the JSON summary's field)."""
    from kinteach.record.rundemo import RunLogWarning

    flags = {"truncated": False}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RunLogWarning)
        yield flags
    for w in caught:
        if isinstance(w.message, RunLogWarning):
            click.echo(f"kinteach: warning: {w.message}", err=True)
            flags["truncated"] = flags["truncated"] or w.message.truncated
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)

"""``kinteach robots list``: the robots ``--robot NAME`` accepts, with their frames."""

from __future__ import annotations

import click

from kinteach.cli.options import emit_json, json_option, say


@click.group()
def robots() -> None:
    """Robots that run by name: the shipped ones and, with ``pip install 'kinteach[robots]'``,
    example-robot-data's arms."""


@robots.command("list")
@json_option
def list_cmd(as_json: bool) -> None:
    """List the robots with their DoF and semantic frames (a table on stderr, or JSON).

    \b
    Example:
      kinteach robots list
      kinteach robots list --json
    """
    from kinteach.robot.listing import describe_robots

    doc = describe_robots()
    if as_json:
        emit_json(doc)
        return
    for r in doc["robots"]:
        if not r["available"]:
            say(f"{r['name']:16s} (needs pip install 'kinteach[robots]')  {r['description']}")
            continue
        frames = ", ".join(f"{k}={v}" for k, v in r["frames"].items())
        say(f"{r['name']:16s} {r['dof']:2d} DoF  {frames}  {r['description']}")

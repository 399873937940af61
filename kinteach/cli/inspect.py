"""``kinteach inspect``: the summary of a run log."""

from __future__ import annotations

import click

from kinteach.cli.options import emit_json, json_option

CONFIG_SHOWN = 60  # characters of long metadata values shown in the table


@click.command("inspect")
@click.argument("run", type=click.Path(dir_okay=False, allow_dash=True))
@json_option
def inspect_cmd(run, as_json):
    """Summarize the run log RUN (.mcap): status, duration, topics, frame errors, interactions
    and metadata, as tables (stderr) or one JSON document (stdout).

    \b
    Example:
      kinteach run --robot lwr4 --primitive primitives/pick.json --controller position -o r1.mcap
      kinteach inspect r1.mcap
      kinteach inspect r1.mcap --json > r1.inspect.json
    """
    from kinteach.record import RunLog
    from kinteach.record.report import run_report

    r = run_report(RunLog.open(run))
    if as_json:
        emit_json(r)
        return
    _print(r)


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{v * 1000:.2f}"


def _print(r: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(stderr=True)
    steps = "-" if r["steps"] is None else str(r["steps"])
    con.print(
        f"[bold]{r['file']}[/]  status [bold]{r['status']}[/]  "
        f"duration {r['duration_s']:.3f} s  steps {steps}  samples {r['samples']}  "
        f"urdf {'yes' if r['urdf'] else 'no'}"
    )
    topics = Table("topic", "messages", title="topics")
    for topic, n in r["topics"].items():
        topics.add_row(topic, str(n))
    con.print(topics)
    if r["frames"]:
        frames = Table("frame", "error max [mm]", "error rms [mm]", "final [m]", title="frames")
        for name, f in r["frames"].items():
            final = "-" if f["final"] is None else ", ".join(f"{v:.4f}" for v in f["final"])
            frames.add_row(name, _mm(f["error_max_m"]), _mm(f["error_rms_m"]), final)
        con.print(frames)
    if r["interaction"]:
        inter = Table("frame", "start [s]", "stop [s]", "force max [N]", title="interaction")
        for w in r["interaction"]:
            inter.add_row(
                w["frame"], f"{w['start']:.3f}", f"{w['stop']:.3f}", f"{w['force_max_n']:.2f}"
            )
        con.print(inter)
    meta = Table("key", "value", title="metadata")
    for k, v in r["metadata"].items():
        meta.add_row(k, v if len(v) <= CONFIG_SHOWN else v[: CONFIG_SHOWN - 3] + "...")
    con.print(meta)

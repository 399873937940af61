"""``kinteach show``: a primitive's parameters and lineage."""

from __future__ import annotations

import click

from kinteach.cli.options import emit_json, json_option


@click.command()
@click.argument("primitive", type=click.Path(dir_okay=False))
@json_option
def show(primitive, as_json):
    """Show PRIMITIVE's parameters and lineage as a table (stderr) or JSON (stdout).

    \b
    Example:
      kinteach show primitives/pick.json
      kinteach show primitives/pick.json --json \
          | python -c 'import json, sys; print(json.load(sys.stdin)["revision"])'
    """
    from kinteach.primitive import load_primitive
    from kinteach.primitive.summary import primitive_summary

    s = primitive_summary(load_primitive(primitive))
    if as_json:
        emit_json(s)
        return
    from rich.console import Console
    from rich.table import Table

    con = Console(stderr=True)
    parent = (s["parent_sha256"] or "-")[:12]
    con.print(
        f"[bold]{s['name']}[/] revision {s['revision']}  sha {s['content_sha256'][:12]}  "
        f"parent {parent}"
    )
    con.print(
        f"frame {s['frame']}  dims {', '.join(s['dims'])} [{', '.join(s['units'])}]  "
        f"{s['states']} states x {s['gaussians']} gaussian(s)  dt {s['sample_period_s']:.4g} s"
        f"  duration {s['duration_s']:.2f} s  time {s['time_axis']}  blend {s['blend']}"
    )
    prov = s["provenance"]
    for src in prov.get("sources", []):
        con.print(f"  source {src.get('file')}  {str(src.get('sha256'))[:12]}")
    if "eta" in prov:
        con.print(
            f"  refined with eta {prov['eta']}, window {prov.get('window')}, "
            f"updated states {prov.get('updated_states')}"
        )
    table = Table(
        "state",
        "t mean [s]",
        "t std [s]",
        *[f"{d} mean" for d in s["dims"]],
        "a_ii",
        title="states",
    )
    for row in s["state_table"]:
        table.add_row(
            str(row["state"]),
            f"{row['t_mean_s']:.3f}",
            f"{row['t_std_s']:.3f}",
            *[f"{v:.4f}" for v in row["mean"]],
            f"{row['a_stay']:.4f}",
        )
    con.print(table)

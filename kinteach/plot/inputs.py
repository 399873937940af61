"""``kinteach plot``'s library call: read the inputs by extension and draw the right picture.

- ``.json``: primitives (``kinteach.primitive.load_primitive``), drawn oldest revision first;
- ``.csv`` / ``.npz``: demonstrations (``kinteach.demo.readers.read_demo``);
- ``.mcap``: one run log (``plot_run``), alone.

Demonstrations may also come through ``demos`` (any reader format, run logs included: their
frame trajectory is the demo).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from kinteach.errors import InputError
from kinteach.fileio import check_output_path

PRIMITIVE_SUFFIXES = (".json",)
DEMO_SUFFIXES = (".csv", ".npz")
RUN_SUFFIXES = (".mcap",)


def plot_inputs(
    inputs: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    demos: Sequence[str | os.PathLike[str]] = (),
    method: str = "continuous",
    force: bool = False,
) -> str:
    """Draw ``inputs`` (and ``demos``) to the PNG ``out``; return a one-line description.

    Raises InputError (before anything is written) for an unknown extension, a run log mixed
    with other inputs, an output that is not a .png or exists without ``force``.
    """
    if str(out) != "-":
        if Path(out).suffix.lower() != ".png":
            raise InputError("the output must be a .png file", path=out)
        check_output_path(out, force=force)
    if not inputs and not demos:
        raise InputError("nothing to plot: give primitives (.json), demos or a run log (.mcap)")
    prim_paths, demo_paths, run_paths = [], [], []
    for p in inputs:
        suffix = Path(p).suffix.lower()
        if suffix in PRIMITIVE_SUFFIXES:
            prim_paths.append(p)
        elif suffix in DEMO_SUFFIXES:
            demo_paths.append(p)
        elif suffix in RUN_SUFFIXES:
            run_paths.append(p)
        else:
            raise InputError(
                f"unknown input type {suffix or '(no suffix)'!r}; allowed: .json (primitive), "
                ".csv/.npz (demonstration), .mcap (run log)",
                path=p,
            )
    if run_paths:
        if len(run_paths) > 1 or prim_paths or demo_paths or demos:
            raise InputError("a run log (.mcap) is plotted alone: give one .mcap and nothing else")
        from kinteach.plot.run import plot_run

        plot_run(run_paths[0], out, force=force)
        return f"run {Path(run_paths[0]).name}"

    from kinteach.demo.readers import read_demo
    from kinteach.plot.primitive import plot_primitive
    from kinteach.primitive import load_primitive

    prims = sorted((load_primitive(p) for p in prim_paths), key=lambda q: q.revision)
    demo_list = [read_demo(p) for p in [*demo_paths, *demos]]
    plot_primitive(prims, demo_list, out, method=method, force=force)
    return f"{len(prims)} primitive(s), {len(demo_list)} demonstration(s)"

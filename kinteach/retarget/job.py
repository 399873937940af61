"""The ``kinteach retarget`` jobs: read, retarget, write, summarise (what the CLI calls)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.errors import InputError
from kinteach.fileio import check_output_path, sha256_file

OUTPUT_SUFFIXES = (".csv", ".mcap")


def summarize(res: Any) -> dict[str, Any]:
    """Marker errors (m) of a Retargeted: median and max overall, max per marker."""
    E = res.errors  # (T, M)
    return {
        "samples": int(res.t.size),
        "duration_s": float(res.t[-1] - res.t[0]),
        "marker_error_median_m": float(np.median(E)),
        "marker_error_max_m": float(E.max()),
        "marker_error_max_by_marker_m": {
            m: float(E[:, i].max()) for i, m in enumerate(res.markers)
        },
        "base_travel_m": float(np.linalg.norm(res.base_pos - res.base_pos[0], axis=1).max()),
    }


def retarget_file(
    markers_path: str | os.PathLike[str],
    robot_spec: str,
    mapping_path: str | os.PathLike[str] | None,
    output: str | os.PathLike[str],
    *,
    force: bool = False,
) -> dict[str, Any]:
    """Retarget a marker CSV and write the demonstration (.csv or .mcap); return the summary."""
    from kinteach.retarget.demo import (
        default_frames,
        retargeted_demo,
        write_demo_csv,
        write_run_log,
    )
    from kinteach.retarget.mapping import load_mapping
    from kinteach.retarget.markers import read_markers
    from kinteach.retarget.simulate import retarget
    from kinteach.robot import load_robot

    out = Path(output)
    if out.suffix.lower() not in OUTPUT_SUFFIXES:
        raise InputError(
            f"unknown output format {out.suffix or '(no suffix)'!r}; allowed: .csv, .mcap",
            path=out,
        )
    check_output_path(out, force=force)
    robot = load_robot(robot_spec)
    mapping = load_mapping(mapping_path, robot)
    traj = read_markers(markers_path, required=mapping.markers)
    res = retarget(robot, traj, mapping)
    summary = {"output": str(output), "robot": robot.name, **summarize(res)}
    frames = default_frames(robot, res)
    provenance = {
        "markers": Path(markers_path).name,
        "markers_sha256": sha256_file(markers_path),
        "mapping": Path(mapping.source).name,
        "mapping_sha256": sha256_file(mapping.source),
    }
    if out.suffix.lower() == ".csv":
        demo = retargeted_demo(robot, res, frames)
        comments = [
            "kinteach retarget: observational demonstration by marker control ([Lee2011] III)",
            f"robot: {robot.name}",
            *(f"{k}: {v}" for k, v in provenance.items()),
            "columns: t [s]; joints [rad]; <frame>.x/y/z [m] and <frame>.rx/ry/rz [rad] on the"
            " fixed base; base.* = floating base of the simulation (ignored by the robot)",
        ]
        write_demo_csv(out, demo, force=force, comments=comments)
    else:
        write_run_log(
            out, robot, res, list(frames), force=force, metadata=provenance, summary=summary
        )
    return summary


def write_dancer(
    output: str | os.PathLike[str], *, seed: int, duration: float, rate: float, force: bool
) -> int:
    """Write the synthetic dancer's marker CSV; return the number of samples."""
    from kinteach.demo.dance import DancerBody, DanceSpec, dance_markers
    from kinteach.retarget.markers import write_markers

    if seed < 0:
        raise InputError(f"--seed must be >= 0, got {seed}")
    try:
        spec = DanceSpec(duration=duration, rate=rate)
    except ValueError as e:
        raise InputError(str(e)) from None
    check_output_path(output, force=force)
    traj = dance_markers(DancerBody(), spec, np.random.default_rng(seed))
    comment = (
        "kinteach synthetic dancer (kinteach.demo.dance): seed 001 VI's dance\n"
        f"seed: {seed}\nduration: {duration:g} s\nrate: {rate:g} Hz\n"
        "columns: t [s]; <marker>_x/_y/_z [m], z up, facing +x"
    )
    write_markers(output, traj, force=force, comment=comment)
    return int(traj.t.size)

"""The ``kinteach run`` options a sweep spec may set, by their long names, and the
``RunConfig`` they make.

A spec's ``[base]`` and ``[grid]`` use the flags' long names without dashes in front
(``teach-script``, ``f-s``, ``ttc-order``); this table is the one place that says what each
one is and how it reaches :class:`kinteach.sim.config.RunConfig`, mirroring ``kinteach.cli.run``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from kinteach.errors import InputError


@dataclass(frozen=True, slots=True)
class RunOption:
    """One ``kinteach run`` option: its kind (``path``, ``float``, ``int``, ``str``, ``list``,
    ``table``), the choices of a ``str`` option and, for a TTC/tube flag, its controller-option
    name."""

    kind: str
    choices: tuple[str, ...] = ()
    controller_key: str | None = None


CONTROLLERS = ("ttc", "tube", "impedance", "position")
RUN_OPTIONS: dict[str, RunOption] = {
    "robot": RunOption("str"),  # a shipped name or a path (resolved when it exists as a path)
    "primitive": RunOption("path"),
    "nullspace": RunOption("path"),
    "controller": RunOption("str", CONTROLLERS),
    "teach-script": RunOption("path"),
    "scene": RunOption("path"),
    "controller-config": RunOption("path"),
    "duration": RunOption("float"),
    "log-rate": RunOption("float"),
    "frame": RunOption("table"),
    "tube": RunOption("list", controller_key="tube"),
    "f-i": RunOption("float", controller_key="f_i"),
    "f-s": RunOption("float", controller_key="f_s"),
    "admittance": RunOption("float", controller_key="admittance"),
    "ttc-order": RunOption("int", controller_key="ttc_order"),
    "ttc-settling": RunOption("float", controller_key="ttc_settling"),
    "interaction": RunOption("str", ("along_force", "full"), controller_key="interaction"),
    "wait-for-touch": RunOption(
        "str", ("none", "start", "goal", "both"), controller_key="wait_for_touch"
    ),
}
REQUIRED = ("robot", "primitive", "controller")


def check_value(name: str, value: Any, where: str, path: Any) -> Any:
    """``value`` of option ``name`` checked against its kind (InputError naming ``where``)."""
    opt = RUN_OPTIONS[name]
    ok = {
        "path": isinstance(value, str) and value != "",
        "str": isinstance(value, str) and value != "",
        "float": isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value),
        "int": isinstance(value, int) and not isinstance(value, bool),
        "list": isinstance(value, list) and all(isinstance(v, str) for v in value),
        "table": isinstance(value, dict) and all(isinstance(v, str) for v in value.values()),
    }[opt.kind]
    if ok and opt.choices and value not in opt.choices:
        ok = False
    if not ok:
        allowed = {
            "path": "a file name (relative to the spec's folder)",
            "str": "a string",
            "float": "a finite number",
            "int": "an integer",
            "list": "a list of strings",
            "table": "a table of strings (NAME = LINK)",
        }[opt.kind]
        if opt.choices:
            allowed = "one of " + ", ".join(opt.choices)
        raise InputError(f"{where}: must be {allowed}, got {value!r}", path=path)
    if opt.kind == "float" and isinstance(value, int | float):  # checked above
        return float(value)
    return value


def resolve_path(value: str, base_dir: Path) -> str:
    """A path option relative to the spec's folder, as an absolute path."""
    p = Path(value).expanduser()
    return os.fspath(p if p.is_absolute() else (base_dir / p).resolve())


def resolve_robot(value: str, base_dir: Path) -> str:
    """A robot: a shipped name stays a name; an existing path relative to the spec is made
    absolute."""
    p = Path(value).expanduser()
    candidate = p if p.is_absolute() else base_dir / p
    return os.fspath(candidate.resolve()) if candidate.exists() else value


def run_config(options: Mapping[str, Any], teach_script: Any = None) -> Any:
    """The ``RunConfig`` of a task's resolved options (``teach_script`` replaces the option's
    file when the task changed fields of it). Checks as ``kinteach run`` does."""
    from kinteach.sim.config import RunConfig, load_controller_config

    controller = options["controller"]
    flags: dict[str, Any] = {}
    for name, opt in RUN_OPTIONS.items():
        if opt.controller_key is not None and name in options:
            if controller not in ("ttc", "tube") or (name == "tube") != (controller == "tube"):
                raise InputError(
                    f"{name} applies to controller {'tube' if name == 'tube' else 'ttc'} only"
                )
            value = options[name]
            flags[opt.controller_key] = ";".join(value) if name == "tube" else value
    controller_options = load_controller_config(options.get("controller-config"), controller, flags)
    script = teach_script if teach_script is not None else options.get("teach-script")
    kw: dict[str, Any] = {}
    if "log-rate" in options:
        kw["log_rate"] = options["log-rate"]
    try:
        return RunConfig(
            robot=options["robot"],
            primitive=options["primitive"],
            controller=controller,
            frames=dict(options.get("frame", {})),
            nullspace=options.get("nullspace"),
            teach_script=script,
            scene=options.get("scene"),
            duration=options.get("duration"),
            controller_options=controller_options,
            **kw,
        )
    except ValueError as e:  # RunConfig's own checks: say them with the option's long name
        text = str(e).replace("RunConfig.log_rate", "log-rate").replace("RunConfig.", "")
        raise InputError(text) from None

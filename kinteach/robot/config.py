"""robot.toml: semantic frames, home configuration, joint dynamics and default gains.

```toml
name = "lwr4"                   # optional (default: the URDF's robot name)
description = "..."             # optional
[frames]                        # semantic name -> URDF link
ee = "flange"
[home_deg]                      # or [home] in rad (m for prismatic joints); absent joints: 0
joint_a1 = -7.0
[dynamics]                      # scalar for every joint, or a table by joint name
armature = 0.02                 # kg m^2 (kg for prismatic), both simulators
damping = 0.0                   # N m s/rad, both simulators (overrides URDF <dynamics damping>)
[gains]                         # free-form; tables keyed by joint names become (nq,) arrays
joint_kp = { joint_a1 = 2000.0 }
[tube]                          # the tube controller's frames and gains (kinteach.robot.tube)
frames = { ee = "pose", elbow = "position" }
```
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinteach._toml import tomllib
from kinteach.checks import is_finite_number
from kinteach.errors import InputError
from kinteach.robot.tube import FALLBACK, TubeDefaults, read_tube_table

TOP_KEYS = ("name", "description", "frames", "home", "home_deg", "dynamics", "gains", "tube")
DYNAMICS_KEYS = ("armature", "damping")


@dataclass(frozen=True, slots=True)
class RobotConfig:
    """The raw (validated for shape, not yet against the URDF) contents of a robot.toml."""

    path: Path | None = None
    name: str | None = None
    description: str = ""
    frames: dict[str, str] = field(default_factory=dict)
    home: dict[str, float] = field(default_factory=dict)  # rad
    armature: float | dict[str, float] = 0.0
    damping: float | dict[str, float] | None = None
    gains: dict[str, Any] = field(default_factory=dict)
    tube: TubeDefaults = FALLBACK  # [tube]; without it, the fallback rule


def read_config(path: Path) -> RobotConfig:
    """Read and shape-check a robot.toml; unknown keys are errors naming the key."""
    from kinteach.limits import MAX_TOML_BYTES, check_size

    check_size(path, MAX_TOML_BYTES, "robot.toml")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", path=path) from None
    except UnicodeDecodeError as e:
        raise InputError(f"not UTF-8 text (byte {e.start}): TOML is UTF-8", path=path) from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"not valid TOML: {e}", path=path) from None
    except RecursionError:
        raise InputError("not valid TOML: nested too deeply", path=path) from None
    except ValueError as e:  # e.g. an integer of more than 4300 digits (int() refuses it)
        raise InputError(f"not valid TOML: {e}", path=path) from None

    def fail(msg: str) -> InputError:
        return InputError(msg, path=path)

    for key in doc:
        if key not in TOP_KEYS:
            raise fail(f"unknown key {key!r}; allowed: {', '.join(TOP_KEYS)}")
    frames = doc.get("frames", {})
    if not isinstance(frames, dict) or not all(isinstance(v, str) for v in frames.values()):
        raise fail("[frames] must map names to link names (strings)")
    if "home" in doc and "home_deg" in doc:
        raise fail("give [home] (rad) or [home_deg], not both")
    home_key = "home_deg" if "home_deg" in doc else "home"
    home = _numbers(doc.get(home_key, {}), f"[{home_key}]", fail)
    if home_key == "home_deg":
        home = {k: float(np.radians(v)) for k, v in home.items()}
    dyn = doc.get("dynamics", {})
    if not isinstance(dyn, dict):
        raise fail("[dynamics] must be a table")
    for key in dyn:
        if key not in DYNAMICS_KEYS:
            raise fail(f"unknown key dynamics.{key}; allowed: {', '.join(DYNAMICS_KEYS)}")
    armature = _scalar_or_table(dyn.get("armature", 0.0), "dynamics.armature", fail)
    damping = (
        _scalar_or_table(dyn["damping"], "dynamics.damping", fail) if "damping" in dyn else None
    )
    gains = doc.get("gains", {})
    if not isinstance(gains, dict):
        raise fail("[gains] must be a table")
    name = doc.get("name")
    if name is not None and not isinstance(name, str):
        raise fail("name must be a string")
    tube = read_tube_table(doc["tube"], fail) if "tube" in doc else FALLBACK
    return RobotConfig(
        path, name, str(doc.get("description", "")), dict(frames), home, armature, damping, gains,
        tube,
    )  # fmt: skip


def _show(v: object) -> str:
    """A value for a one-line message (a 400-digit integer is shortened)."""
    text = repr(v)
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def _numbers(table: Any, where: str, fail) -> dict[str, float]:
    if not isinstance(table, dict):
        raise fail(f"{where} must be a table of joint name = number")
    out = {}
    for k, v in table.items():
        if not is_finite_number(v):
            raise fail(f"{where} {k} = {_show(v)}: not a finite number")
        out[k] = float(v)
    return out


def _scalar_or_table(value: Any, where: str, fail) -> float | dict[str, float]:
    if isinstance(value, dict):
        table = _numbers(value, where, fail)
        if any(v < 0 for v in table.values()):
            raise fail(f"{where}: values must be >= 0")
        return table
    if not is_finite_number(value) or not value >= 0:
        raise fail(
            f"{where} = {_show(value)}: must be a finite number >= 0 or a table by joint name"
        )
    return float(value)


def per_joint(
    value: float | Mapping[str, float], joints: tuple[str, ...], where: str, path: Path | None
) -> np.ndarray:
    """A scalar or a {joint: value} table as an (nq,) array in ``joints`` order (absent: 0)."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(joints))
        if unknown:
            raise InputError(
                f"{where}: unknown joints {unknown}; joints: {', '.join(joints)}", path=path
            )
        return np.array([float(value.get(j, 0.0)) for j in joints])
    return np.full(len(joints), float(value))


def resolve_gains(gains: Mapping[str, Any], joints: tuple[str, ...], path: Path | None) -> dict:
    """Gains with every table keyed only by joint names turned into an (nq,) array."""
    out: dict[str, Any] = {}
    for k, v in gains.items():
        if isinstance(v, Mapping) and v and set(v) <= set(joints):
            out[k] = per_joint(
                _numbers(v, f"gains.{k}", lambda m: InputError(m, path=path)),
                joints,
                f"gains.{k}",
                path,
            )
        elif isinstance(v, Mapping) and v and set(v) & set(joints):
            raise InputError(
                f"gains.{k}: unknown joints {sorted(set(v) - set(joints))}; "
                f"joints: {', '.join(joints)}",
                path=path,
            )
        else:
            out[k] = v
    return out

"""The tube controller's options: ``--controller-config`` TOML, flags and their validation.

Which frames carry a tube and with which parameters (:func:`resolve_frames`), the radius
overrides of ``--tube`` (:func:`parse_radius_overrides`), the config file
(:func:`load_tube_config`, :func:`with_config`) and eq. 4's radius floors
(:func:`tube_epsilons`). The defaults are the robot's: its robot.toml ``[tube]`` table
(frames, position-controlled frames, [Lee2011] Table II's gains), or for a robot without one
the fallback rule of :data:`kinteach.robot.tube.FALLBACK` (positions with the hands' gains,
orientations with the hand's unless the frame is ``torso`` or ``chest``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinteach._toml import tomllib
from kinteach.errors import InputError
from kinteach.robot.tube import FALLBACK, TubeDefaults

FRAME_KEYS = ("kind", "k0_t", "kl_t", "Fmax_t", "delta_t", "k0_r", "kl_r", "Fmax_r", "delta_r",
              "k0", "kl", "Fmax")  # fmt: skip
TOP_KEYS = ("frames", "tube", "config", "zeta", "omega_floor", "damping_every", "eps_t", "eps_r",
            "position_frames")  # fmt: skip


def default_gains(frame: str, component: str) -> tuple[float, float, float]:
    """Table II ``(k0, kl, Fmax)`` for a frame's ``"t"`` (translation) or ``"r"`` component by
    the fallback rule (a robot without ``[tube]``; a robot's own: ``robot.tube.gains_for``)."""
    return FALLBACK.gains_for(frame, component)


def robot_tube(robot: object) -> TubeDefaults:
    """The robot's tube frames and gains (``Robot.tube``), the fallback rule without a robot."""
    tube = getattr(robot, "tube", None)
    return tube if isinstance(tube, TubeDefaults) else FALLBACK


@dataclass(frozen=True, slots=True)
class TubeFrameSpec:
    """One tube frame's parameters: ``(k0, kl, Fmax)`` per component (None: no potential) and
    optional constant radii overriding the primitive's (``inf``: no wall, i.e. no tube)."""

    name: str
    translation: tuple[float, float, float] | None
    rotation: tuple[float, float, float] | None
    delta_t: float | None = None
    delta_r: float | None = None


def _kind_parts(kind: str) -> tuple[bool, bool]:
    if kind not in ("pose", "position", "orientation", "none"):
        raise InputError(f"tube frame kind {kind!r}: use pose, position, orientation or none")
    return kind in ("pose", "position"), kind in ("pose", "orientation")


def nonnegative_float(value: Any, what: str) -> float:
    """``value`` as a float >= 0 (inf allowed), else an InputError naming ``what``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} = {value!r} is not a number") from None
    if math.isnan(v) or v < 0.0:
        raise InputError(f"{what} = {value!r} must be >= 0")
    return v


def _number(v: Any) -> float | None:
    """``v`` as a float if it is an int or float (not a bool) that fits a float, else None."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    try:
        return float(v)
    except OverflowError:  # an int beyond the float range
        return None


def _check(key: str, v: Any, *, positive: bool, allow_inf: bool, path: Any) -> None:
    x = _number(v)
    ok = x is not None and not math.isnan(x) and (x > 0.0 if positive else x >= 0.0)
    ok = ok and (allow_inf or math.isfinite(x))  # type: ignore[arg-type]
    if not ok:
        need = "a number > 0" if positive else "a number >= 0"
        raise InputError(
            f"tube option {key} = {v!r}: must be {need}"
            + (" (inf: no tube wall)" if allow_inf else ", finite"),
            path=path,
        )


def validate_options(options: Mapping[str, Any], path: Any = None) -> None:
    """Check tube-controller options (``--controller-config`` TOML and flags) before a run.

    Top level: ``zeta`` (> 0), ``omega_floor`` (>= 0, rad/s), ``damping_every`` (integer
    >= 1, steps), ``eps_t`` (>= 0, m), ``eps_r`` (>= 0, rad), ``position_frames`` (list of
    frame names), ``tube`` (``"FRAME=DELTA_T[,DELTA_R];..."`` or a table ``{FRAME = {delta_t,
    delta_r}}``), ``[frames.NAME]`` tables with the keys of :data:`FRAME_KEYS` (``kind``:
    pose | position | orientation | none; ``k0*, kl*, Fmax*`` > 0; ``delta_*`` >= 0 m or rad,
    ``inf`` = no wall). InputError naming the key (``frames.r_hand.k0_t``) and ``path``.
    Frame names are checked against the robot when the run is prepared.
    """
    for key, v in options.items():
        if key not in TOP_KEYS or key == "config":
            allowed = ", ".join(k for k in TOP_KEYS if k != "config")
            raise InputError(f"unknown tube option {key!r}; allowed: {allowed}", path=path)
        if key == "zeta":
            _check(key, v, positive=True, allow_inf=False, path=path)
        elif key in ("omega_floor", "eps_t", "eps_r"):
            _check(key, v, positive=False, allow_inf=False, path=path)
        elif key == "damping_every":
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 10**6:
                raise InputError(f"tube option damping_every = {v!r}: must be an integer "
                                 "from 1 to 1000000 (steps)", path=path)  # fmt: skip
        elif key == "position_frames":
            if not isinstance(v, list | tuple) or not all(isinstance(f, str) for f in v):
                raise InputError(f"tube option position_frames = {v!r}: must be a list of "
                                 "frame names", path=path)  # fmt: skip
        elif key == "tube":
            if isinstance(v, str):
                try:
                    parse_radius_overrides(v)
                except InputError as e:
                    raise InputError(f"tube option tube: {e.args[0]}", path=path) from None
            elif isinstance(v, Mapping):
                for f, d in v.items():
                    if not isinstance(d, Mapping):
                        raise InputError(f"tube option tube.{f} must be a table {{delta_t, "
                                         "delta_r}}", path=path)  # fmt: skip
                    for k2, x in d.items():
                        if k2 not in ("delta_t", "delta_r"):
                            raise InputError(f"unknown tube option tube.{f}.{k2}; allowed: "
                                             "delta_t, delta_r", path=path)  # fmt: skip
                        _check(f"tube.{f}.{k2}", x, positive=False, allow_inf=True, path=path)
            else:
                raise InputError("tube option tube must be 'FRAME=DELTA_T[,DELTA_R];...' or a "
                                 "table", path=path)  # fmt: skip
        elif key == "frames":
            if not isinstance(v, Mapping):
                raise InputError("tube option frames must be a table of [frames.NAME] tables",
                                 path=path)  # fmt: skip
            for f, d in v.items():
                if not isinstance(d, Mapping):
                    raise InputError(f"tube option frames.{f} must be a table", path=path)
                for k2, x in d.items():
                    name = f"frames.{f}.{k2}"
                    if k2 not in FRAME_KEYS:
                        raise InputError(f"unknown tube option {name}; allowed: "
                                         + ", ".join(FRAME_KEYS), path=path)  # fmt: skip
                    if k2 == "kind":
                        if x not in ("pose", "position", "orientation", "none"):
                            msg = f"tube option {name} = {x!r}: use pose, position, orientation"
                            raise InputError(msg + " or none", path=path)
                    elif k2.startswith("delta"):
                        _check(name, x, positive=False, allow_inf=True, path=path)
                    else:
                        _check(name, x, positive=True, allow_inf=False, path=path)


def parse_radius_overrides(text: str) -> dict[str, dict[str, float]]:
    """``"r_hand=0.05,0.3;torso=,0.05;r_elbow=inf"`` -> {frame: {delta_t, delta_r}} (m, rad)."""
    out: dict[str, dict[str, float]] = {}
    for item in filter(None, (s.strip() for s in str(text).replace(" ", "").split(";"))):
        if "=" not in item:
            raise InputError(f"--tube entry {item!r}: expected FRAME=DELTA_T[,DELTA_R]")
        frame, vals = item.split("=", 1)
        parts = vals.split(",")
        if len(parts) > 2:
            raise InputError(f"--tube entry {item!r}: at most two radii (translation, rotation)")
        d: dict[str, float] = {}
        for key, v in zip(("delta_t", "delta_r"), parts, strict=False):
            if v != "":
                d[key] = nonnegative_float(v, f"--tube {frame} {key}")
        out[frame] = d
    return out


def resolve_frames(
    robot: TubeDefaults, prim_frames: Mapping[str, tuple[bool, bool]], options: Mapping[str, Any]
) -> tuple[list[TubeFrameSpec], tuple[str, ...]]:
    """The tube frames and the position-controlled frames of a run.

    Tube frames: the robot's (``robot.frames``, robot.toml ``[tube]``; a robot without it has
    none) plus the primitive's frames, minus the position-controlled ones
    (``robot.position_frames``, option ``position_frames``), with the robot's gains
    (``robot.gains_for``), then the per-frame options (``frames``/``config`` TOML ``[frames.X]``:
    ``kind``, ``k0_t, kl_t, Fmax_t, delta_t, k0_r, kl_r, Fmax_r, delta_r``, or ``k0, kl, Fmax``
    for a frame with one component; ``tube``: radius overrides, :func:`parse_radius_overrides`).
    """
    per_frame: dict[str, dict[str, Any]] = {}
    for f, d in dict(options.get("frames") or {}).items():
        per_frame.setdefault(f, {}).update(dict(d))
    tube = options.get("tube")
    if tube:
        for f, d in (parse_radius_overrides(tube) if isinstance(tube, str) else tube).items():
            per_frame.setdefault(f, {}).update(dict(d))
    pos_frames = tuple(options.get("position_frames", robot.position_frames))
    kinds: dict[str, list[bool]] = {}
    for f, kind in robot.frames.items():
        kinds[f] = list(_kind_parts(kind))
    for f, (has_t, has_r) in prim_frames.items():
        k = kinds.setdefault(f, [False, False])
        k[0] |= has_t
        k[1] |= has_r
    for f, d in per_frame.items():
        if "kind" in d:
            kinds[f] = list(_kind_parts(str(d["kind"])))
        elif f not in kinds:
            raise InputError(f"tube frame {f!r} is not a tube frame; give it a kind")
    specs = []
    for f, (has_t, has_r) in kinds.items():
        if f in pos_frames or not (has_t or has_r):
            continue
        d = per_frame.get(f, {})
        bad = [k for k in d if k not in FRAME_KEYS]
        if bad:
            raise InputError(
                f"tube frame {f!r}: unknown key {bad[0]!r}; allowed: " + ", ".join(FRAME_KEYS)
            )
        single = "t" if has_t and not has_r else ("r" if has_r and not has_t else None)
        comps = {}
        for c, has in (("t", has_t), ("r", has_r)):
            if not has:
                comps[c] = None
                continue
            vals = list(robot.gains_for(f, c))
            for j, key in enumerate(("k0", "kl", "Fmax")):
                if f"{key}_{c}" in d:
                    vals[j] = nonnegative_float(d[f"{key}_{c}"], f"tube frame {f} {key}_{c}")
                elif key in d and single == c:
                    vals[j] = nonnegative_float(d[key], f"tube frame {f} {key}")
            comps[c] = tuple(vals)
        dt_ = d.get("delta_t")
        dr_ = d.get("delta_r")
        specs.append(
            TubeFrameSpec(
                f,
                comps["t"],  # type: ignore[arg-type]
                comps["r"],  # type: ignore[arg-type]
                None if dt_ is None else nonnegative_float(dt_, f"tube frame {f} delta_t"),
                None if dr_ is None else nonnegative_float(dr_, f"tube frame {f} delta_r"),
            )
        )
    return specs, pos_frames


def load_tube_config(path: str | Path) -> dict[str, Any]:
    """A tube-controller TOML: top-level ``zeta``, ``omega_floor``, ``damping_every``, ``eps_t``,
    ``eps_r``, ``position_frames`` and ``[frames.<name>]`` tables (see :func:`resolve_frames`)."""
    p = Path(path)
    from kinteach.limits import MAX_TOML_BYTES, check_size

    check_size(p, MAX_TOML_BYTES, "tube config")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such tube config file", path=p) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not a valid TOML file: {e}", path=p) from None
    bad = [k for k in doc if k not in TOP_KEYS or k in ("config", "tube")]
    if bad:
        raise InputError(
            f"unknown key {bad[0]!r}; allowed: zeta, omega_floor, damping_every, "
            "eps_t, eps_r, position_frames, [frames.NAME]",
            path=p,
        )
    return doc


def radius_table(
    given: float | None, prim: np.ndarray | None, eps: float, n: int
) -> list[float] | np.ndarray:
    """A frame component's radii (n,) [m or rad]: the override ``given``, else the primitive's
    tube ``prim`` (eq. 4), else the floor ``eps`` (a component the primitive does not describe)."""
    if given is not None:
        return np.full(n, given)
    if prim is not None:
        return prim
    return np.full(n, eps)


def with_config(options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` with a ``config`` TOML file's entries merged in (the options win)."""
    options = dict(options)
    if options.get("config"):
        doc = load_tube_config(options.pop("config"))
        frames_opt = {**doc.pop("frames", {}), **dict(options.get("frames") or {})}
        options = {**doc, **options, "frames": frames_opt}
    return options


def tube_epsilons(options: Mapping[str, Any]) -> tuple[float, float]:
    """``(eps_t [m], eps_r [rad])``, eq. 4's radius floors, from the options (and config)."""
    options = with_config(options)
    return nonnegative_float(options.get("eps_t", 0.01), "eps_t"), nonnegative_float(
        options.get("eps_r", 0.05), "eps_r"
    )

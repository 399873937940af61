"""What a closed-loop run takes (``RunConfig``) and what it returns (``RunResult``)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from kinteach.sim.stats import F_INTERACTION_N

DT_S = 0.001  # control and physics period
LOG_RATE_HZ = 100.0  # heavy topics: /joint_states, /frames, /tf, /wrench, /interaction
MAX_DURATION_S = 1e5  # longest run, s
MAX_LOGGED_SAMPLES = 5e6  # duration x log_rate: ~14 h at 100 Hz, a log of about 1.5 GB
SETTLE_S = 1.0  # default duration = the primitive's generated duration + this settling time

STATUSES = ("ok", "diverged", "interrupted")
METHODS = ("continuous", "duration")  # generation of the reference (docs/design.md 4.2)

PathOrObject = Any  # a path (str | PathLike) or an already loaded object (Primitive, ...)


@dataclass(frozen=True, slots=True)
class RunConfig:
    """One closed-loop run.

    Attributes:
        robot: a shipped robot name (``lwr4``, ``justin19``), a robot folder or a URDF path.
        primitive: the end-effector primitive: a file path or a ``Primitive``. Its ``frame``
            (``ee`` by default) is the robot frame it drives; dims ``x, y, z`` in m, world frame.
        controller: ``position``, ``impedance``, ``ttc`` or ``tube``.
        frames: semantic frame -> URDF link overrides (``--frame ee=LINK``).
        package_dirs: ROS package name -> folder for ``package://`` meshes (``--package-dir``).
        nullspace: an optional second primitive for another frame (e.g. the elbow).
        controller_options: keyword options handed to the controller's factory.
        teach_script: a teach-script path or a loaded ``TeachScript``, or None (no teacher).
        scene: a scene TOML path or a loaded ``Scene``, or None (no obstacles).
        duration: sim time [s]; None = the primitive's generated duration + ``SETTLE_S``.
        dt: control and physics period [s] (1 ms).
        log_rate: rate of the logged topics [Hz]; must divide 1/dt.
        f_interaction: interaction threshold f_i [N] on the applied force norm at a frame.
        seed: seed of any randomness (none of the current components draw random numbers).
        method: how a primitive becomes its frame's reference (docs/design.md 4.2), as
            ``kinteach generate --method``: ``continuous`` ([Lee2011] IV-B) or ``duration``
            ([Saveriano2015] III-A; single-frame primitives).
    """

    robot: str | os.PathLike[str]
    primitive: PathOrObject
    controller: str = "impedance"
    frames: Mapping[str, str] = field(default_factory=dict)
    nullspace: PathOrObject | None = None
    package_dirs: Mapping[str, str] = field(default_factory=dict)
    controller_options: Mapping[str, Any] = field(default_factory=dict)
    teach_script: PathOrObject | None = None
    scene: PathOrObject | None = None
    duration: float | None = None
    dt: float = DT_S
    log_rate: float = LOG_RATE_HZ
    f_interaction: float = F_INTERACTION_N
    seed: int = 0
    method: str = "continuous"

    def __post_init__(self) -> None:
        object.__setattr__(self, "frames", MappingProxyType(dict(self.frames)))
        object.__setattr__(
            self, "controller_options", MappingProxyType(dict(self.controller_options))
        )
        if self.method not in METHODS:
            raise ValueError(f"RunConfig.method must be one of {METHODS}, got {self.method!r}")
        if not (math.isfinite(self.dt) and 0.0 < self.dt <= 0.01):
            raise ValueError(f"RunConfig.dt must be in (0, 0.01] s, got {self.dt}")
        if self.duration is not None and not (
            math.isfinite(self.duration) and self.dt <= self.duration <= MAX_DURATION_S
        ):
            raise ValueError(
                f"RunConfig.duration must be a finite time in [{self.dt:g}, {MAX_DURATION_S:g}] s "
                f"(at least one step), got {self.duration}"
            )
        if not (math.isfinite(self.log_rate) and 0.0 < self.log_rate <= 1.0 / self.dt):
            raise ValueError(
                f"RunConfig.log_rate must be in (0, {1.0 / self.dt:g}] Hz, got {self.log_rate}"
            )
        if self.duration is not None and self.duration * self.log_rate > MAX_LOGGED_SAMPLES:
            raise ValueError(
                f"RunConfig.duration x log_rate = {self.duration * self.log_rate:.3g} logged "
                f"samples; at most {MAX_LOGGED_SAMPLES:g} (shorten the run or lower the rate)"
            )
        if not (math.isfinite(self.f_interaction) and self.f_interaction >= 0.0):
            raise ValueError(f"RunConfig.f_interaction must be >= 0 N, got {self.f_interaction}")

    @property
    def log_every(self) -> int:
        """Steps between two logged samples."""
        return max(1, round(1.0 / (self.log_rate * self.dt)))


@dataclass(frozen=True, slots=True)
class RunResult:
    """The outcome of ``simulate``.

    Attributes:
        status: ``ok``, ``diverged`` or ``interrupted``.
        summary: the docs/design.md §3.6 summary (with ``realtime_factor``, which the log omits).
        steps: control steps taken.
        wall_s: wall-clock time of the loop [s].
        cause: a one-line reason when the status is not ``ok``.
        taught: the primitive frame's motion at the log rate as columns
            ``t, <dims...>, interaction`` (what ``--demo-out`` writes).
    """

    status: str
    summary: Mapping[str, Any]
    steps: int
    wall_s: float
    cause: str | None = None
    taught: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"RunResult.status must be one of {STATUSES}, got {self.status!r}")


CONTROLLER_CONFIG_KEYS = {
    "ttc": (
        "f_i",
        "f_s",
        "admittance",
        "ttc_order",
        "ttc_settling",
        "hysteresis",
        "force_filter",
        "dwell",
        "release",
        "latch",
        "position_gain",
        "orientation_gain",
        "interaction",
        "wait_for_touch",
        "goal_position",
    ),
    "tube": (
        "frames",
        "tube",
        "zeta",
        "omega_floor",
        "damping_every",
        "eps_t",
        "eps_r",
        "position_frames",
    ),
}
"""Keys a ``--controller-config`` TOML may hold, per controller (flat, top level; the same
names as the ``kinteach run`` flags with ``_``: ``--f-i`` is ``f_i``, ``--ttc-order`` is
``ttc_order``; see ``kinteach.control.ttc_controller.TTCOptions`` for units and ranges). The
tube controller's also take ``[frames.NAME]`` tables (per-frame ``kind``, ``k0_t, kl_t,
Fmax_t, delta_t, k0_r, kl_r, Fmax_r, delta_r``) and ``tube`` (radius overrides, as
``--tube``); see ``kinteach.control.tube_controller.validate_options``."""


def load_controller_config(
    path: str | os.PathLike[str] | None, controller: str, overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Controller options from a TOML file (may be None: flags only), flags winning.

    ``overrides`` (the flags given, None values dropped) replace the file's keys. The merged
    options are validated for ``controller`` (InputError naming the key and the file).
    """
    from kinteach._toml import tomllib

    opts: dict[str, Any] = {}
    if path is not None:
        p = os.fspath(path)
        from kinteach.limits import MAX_TOML_BYTES, check_size

        check_size(p, MAX_TOML_BYTES, "controller config")
        try:
            with open(p, "rb") as f:
                opts = tomllib.load(f)
        except FileNotFoundError:
            from kinteach.errors import InputError

            raise InputError("no such controller config file", path=p) from None
        except (OSError, tomllib.TOMLDecodeError) as e:
            from kinteach.errors import InputError

            raise InputError(f"cannot read controller config: {e}", path=p) from None
    flags = {k: v for k, v in (overrides or {}).items() if v is not None}
    opts.update(flags)
    return validate_controller_options(controller, opts, path)


def validate_controller_options(
    controller: str, options: Mapping[str, Any], path: Any = None
) -> dict[str, Any]:
    """Check ``options`` for ``controller`` (InputError naming the key); returns them as a dict."""
    from kinteach.errors import InputError

    opts = dict(options)
    if not opts:
        return opts
    allowed = CONTROLLER_CONFIG_KEYS.get(controller)
    if allowed is None:
        raise InputError(
            f"controller {controller!r} takes no options (got {', '.join(sorted(opts))}); "
            f"controllers with options: {', '.join(CONTROLLER_CONFIG_KEYS)}",
            path=path,
        )
    for key in opts:
        if key not in allowed:
            raise InputError(
                f"unknown {controller} option {key!r}; allowed: {', '.join(allowed)}", path=path
            )
    if controller == "ttc":
        from kinteach.control.ttc_controller import TTCOptions

        TTCOptions.from_mapping(opts, path=path)
    if controller == "tube":
        from kinteach.control.tube_controller import validate_options

        validate_options(opts, path)
    return opts

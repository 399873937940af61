"""The library's entry points for a notebook, the CLI's twin: numpy arrays in and out.

==================================== =============================================================
``load_primitive(path)``             a primitive JSON file -> ``Primitive``
``save_primitive(prim, path)``       ``Primitive`` -> JSON file; its content SHA-256
``learn(demos, states=7, ...)``      demonstrations -> a batch-learned ``Primitive`` (``kinteach
                                     learn``)
``generate(prim, dt=None, ...)``     ``Primitive`` -> ``Trajectory`` (t (T,), mean, var, tube
                                     (T, D)) (``kinteach generate``)
``refine(prim, demo, eta, ...)``     one incremental refinement -> a new ``Primitive`` (``kinteach
                                     refine``)
``simulate_run(robot, prim, ...)``   a closed-loop simulation -> ``RunResult`` (summary, taught
                                     motion) and optionally a run log (``kinteach run``)
``read_run_log(path)``               a run log -> ``RunLog`` (topics as numpy series)
==================================== =============================================================

A demonstration is a file path (CSV, NPZ, a run log or a ROS 2 bag, as the CLI reads them), a
``Demo``, or arrays: ``(t, X)`` or ``(t, X, mask)`` with t (T,) seconds, X (T, D) in the
primitive's units (m, rad) and mask (T,) bool (True where a teacher touched). Array columns are
named by ``columns`` (default ``x, y, z`` for D = 3, else ``q0 ... q{D-1}``). Nothing here
mutates its inputs; errors are ``kinteach.errors.KinteachError`` subclasses saying what is
allowed. Heavy modules are imported by the call that needs them, so ``import kinteach`` stays
cheap.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Union

import numpy as np

if TYPE_CHECKING:
    from kinteach.demo.types import Demo
    from kinteach.hmm.batch import FitReport
    from kinteach.hmm.generate import Trajectory
    from kinteach.hmm.incremental import RefineReport
    from kinteach.primitive.types import Primitive
    from kinteach.record.reader import RunLog
    from kinteach.sim.config import RunResult

PathLike = Union[str, "os.PathLike[str]"]
#: A demonstration: a file, a ``Demo``, or ``(t, X)`` / ``(t, X, mask)`` arrays.
DemoLike = Union[PathLike, "Demo", tuple]


def load_primitive(path: PathLike) -> Primitive:
    """The primitive in the JSON file ``path`` (format checked, read-only arrays)."""
    from kinteach.primitive import load_primitive as _load

    return _load(path)


def save_primitive(primitive: Primitive, path: PathLike, *, force: bool = False) -> str:
    """Write ``primitive`` to ``path`` (atomically; ``force`` overwrites); its content SHA-256."""
    from kinteach.primitive import save_primitive as _save

    return _save(primitive, path, force=force)


def as_demo(demo: DemoLike, columns: Sequence[str] | None = None) -> Demo:
    """``demo`` as a ``Demo``: a path is read (CSV, NPZ, run log), arrays are wrapped."""
    from kinteach.demo.types import Demo

    if isinstance(demo, Demo):
        return demo
    if isinstance(demo, str | os.PathLike):
        from kinteach.demo.readers import read_demo

        return read_demo(demo)
    if not isinstance(demo, tuple) or len(demo) not in (2, 3):
        raise TypeError(f"a demo is a path, a Demo or (t, X[, mask]) arrays; got {type(demo)}")
    t, X = np.asarray(demo[0], dtype=float), np.asarray(demo[1], dtype=float)
    if X.ndim == 1:
        X = X[:, None]  # (T,) -> (T, 1)
    names = tuple(columns) if columns is not None else _default_columns(X.shape[-1])
    mask = None if len(demo) == 2 else np.asarray(demo[2], dtype=bool)
    return Demo(t=t, data=X, columns=names, source="<arrays>", mask=mask)


def _default_columns(D: int) -> tuple[str, ...]:
    return ("x", "y", "z") if D == 3 else tuple(f"q{i}" for i in range(D))


def learn_with_report(
    demos: Sequence[DemoLike],
    *,
    states: int = 7,
    gaussians: int = 1,
    columns: Sequence[str] | None = None,
    frame: str = "ee",
    name: str = "primitive",
    units: Sequence[str] | None = None,
    seed: int = 0,
    time: str = "aligned",
    blend: str = "smooth",
) -> tuple[Primitive, FitReport]:
    """As ``learn``, with the EM report (iterations, convergence, log-likelihoods)."""
    from kinteach.primitive.ops import learn_primitive

    data = [as_demo(d, columns) for d in demos]
    return learn_primitive(
        data,
        n_states=states,
        n_gaussians=gaussians,
        seed=seed,
        name=name,
        frame=frame,
        units=units,
        time=time,
        blend=blend,
    )


def learn(
    demos: Sequence[DemoLike],
    *,
    states: int = 7,
    gaussians: int = 1,
    columns: Sequence[str] | None = None,
    frame: str = "ee",
    name: str = "primitive",
    units: Sequence[str] | None = None,
    seed: int = 0,
    time: str = "aligned",
    blend: str = "smooth",
) -> Primitive:
    """Batch-learn a left-to-right HMM primitive from ``demos`` (which share their columns).

    Args:
        demos: the demonstrations (module docstring).
        states, gaussians: HMM states N and Gaussians per state M.
        columns: names of the array columns (files name their own).
        frame: the robot frame the columns describe; name: the primitive's name.
        units: one per column (default m for x/y/z, rad otherwise).
        seed: seed of the initialisation.
        time: "aligned" (demos aligned by DTW), "scaled" (to their median duration) or "raw".
        blend: "smooth" (GMR weights) or "eq1" ([Lee2011] eq. 1 as printed).
    """
    primitive, _report = learn_with_report(
        demos, states=states, gaussians=gaussians, columns=columns, frame=frame, name=name,
        units=units, seed=seed, time=time, blend=blend,
    )  # fmt: skip
    return primitive


def generate(
    primitive: Primitive,
    *,
    dt: float | None = None,
    method: str = "continuous",
    epsilon: float = 0.0,
    blend: str | None = None,
) -> Trajectory:
    """The primitive's trajectory: ``t`` (T,) s from 0, ``mean``, ``var`` and ``tube`` (T, D)
    in its units ([Lee2011] eqs. 1-4); ``dt`` in s (default: the demos' period), ``method``
    "continuous" or "duration", ``epsilon`` the tube's margin (>= 0)."""
    from kinteach.primitive.ops import generate_primitive

    return generate_primitive(primitive, method=method, dt=dt, epsilon=epsilon, blend=blend)


def refine_with_report(
    primitive: Primitive,
    demo: DemoLike,
    *,
    eta: float,
    window: tuple[float, float] | str | None = "auto",
    dims: Sequence[str] | None = None,
    on_warning: Callable[[str], None] | None = None,
) -> tuple[Primitive, RefineReport]:
    """As ``refine``, with the refinement report (window, updated and split states);
    ``on_warning(message)`` hears what the refinement warns about (a demo off the primitive's
    time axis, ...)."""
    from kinteach.primitive.ops import refine_primitive

    if isinstance(demo, str | os.PathLike):  # read as the primitive's dims (a run log's frame)
        from kinteach.demo.readers import read_demo

        d = read_demo(demo, primitive=primitive)
    else:
        d = as_demo(demo, primitive.dims)
    return refine_primitive(primitive, d, eta=eta, window=window, dims=dims, on_warning=on_warning)


def refine(
    primitive: Primitive,
    demo: DemoLike,
    *,
    eta: float,
    window: tuple[float, float] | str | None = "auto",
    dims: Sequence[str] | None = None,
) -> Primitive:
    """One incremental refinement of ``primitive`` with ``demo`` ([Lee2011] Sec. IV): a new
    primitive (revision + 1), the input unchanged.

    Args:
        demo: a demonstration (module docstring); array columns are the primitive's dims.
        eta: forgetting factor in (0, 1) (weight of the new demo in the refined states).
        window: "auto" (the span where the mask says the teacher touched), (start, stop) in s,
            or None (the whole demo).
        dims: names of the dims (or frames) to refine; None: all.
    """
    return refine_with_report(primitive, demo, eta=eta, window=window, dims=dims)[0]


def simulate_run(
    robot: PathLike,
    primitive: PathLike | Primitive,
    *,
    controller: str = "impedance",
    duration: float | None = None,
    teach_script: PathLike | None = None,
    log: PathLike | None = None,
    controller_options: Mapping[str, Any] | None = None,
    **config: Any,
) -> RunResult:
    """Simulate ``primitive`` on ``robot`` (a name such as "lwr4" or a robot folder) at 1 kHz.

    Args:
        controller: "impedance", "ttc" or "tube".
        duration: seconds (default: the primitive's duration plus the settle time).
        teach_script: a teacher script (TOML) pushing the robot.
        log: write a run log (MCAP) here (``read_run_log`` reads it back).
        controller_options: the controller's options (as a ``--controller-config`` table).
        **config: other ``kinteach.sim.config.RunConfig`` fields (``nullspace``, ``frames``,
            ``scene``, ``dt``, ``log_rate``, ``f_interaction``, ``seed``).
    Returns:
        the result: ``status``, ``summary`` (the ``--json`` summary of ``kinteach run``),
        ``steps`` and ``taught`` (the taught motion as arrays).
    """
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    cfg = RunConfig(robot, primitive, controller=controller, duration=duration,
                    teach_script=teach_script, controller_options=dict(controller_options or {}),
                    **config)  # fmt: skip
    setup = prepare(cfg)
    if log is None:
        return simulate(setup)
    from kinteach.record import open_run_log

    with open_run_log(log, force=True, metadata=setup.metadata,
                      urdf_text=setup.robot.urdf_text) as writer:  # fmt: skip
        return simulate(setup, writer)


def read_run_log(path: PathLike) -> RunLog:
    """The run log at ``path``: ``metadata``, ``status``, ``summary`` and ``series(topic)``
    (a dict of numpy arrays per field, e.g. ``series("/frames")["frames.ee.pos"]`` (T, 3))."""
    from kinteach.record import RunLog

    return RunLog.open(path)

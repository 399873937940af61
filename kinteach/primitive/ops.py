"""Learning, refining and generating primitives from demonstrations: the library calls behind
``kinteach learn``, ``kinteach refine`` and ``kinteach generate``.

Time: every demo's ``t`` is shifted to start at 0 (seconds). Sampling: the demos learned together
must share their sample period (within ``RATE_TOLERANCE``), because the HMM's transition
probabilities are per sample; a refinement demo at another rate (a run log, say) is resampled to
the primitive's period by linear interpolation.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.fileio import sha256_file
from kinteach.hmm import generate, learn, refine
from kinteach.hmm.batch import FitReport
from kinteach.hmm.generate import Trajectory
from kinteach.hmm.incremental import RefineReport
from kinteach.primitive.io import primitive_to_doc
from kinteach.primitive.types import Primitive
from kinteach.version import __version__

#: EM's relative tolerance on an aligned axis: there the model's parameters come from the
#: segmentation EM finds (``kinteach.hmm.batch.joint_model``), which settles long before the
#: likelihood's sixth digit (``benchmarks/reproduction.py``: 7-16 iterations instead of 22-100,
#: the same RMS within 0.3 mm).
ALIGNED_TOL = 1e-4
RATE_TOLERANCE = 0.05  # relative difference of median sample periods accepted as "the same rate"
MIN_SAMPLES_PER_STATE = 2
MAX_STATES = 200


def _period(demo: Demo) -> float:
    return float(np.median(np.diff(demo.t)))


def _source_entry(demo: Demo) -> dict[str, str]:
    p = Path(demo.source)
    digest = sha256_file(p) if p.is_file() else ""
    return {"file": p.name, "sha256": digest}


def default_units(columns: Sequence[str]) -> tuple[str, ...]:
    """``m`` for position-like names (x, y, z, or ending in .x/.y/.z), ``rad`` otherwise."""
    out = []
    for c in columns:
        leaf = c.rsplit(".", 1)[-1]
        out.append("m" if leaf in ("x", "y", "z") else "rad")
    return tuple(out)


def learn_primitive(
    demos: Sequence[Demo],
    *,
    n_states: int = 7,
    n_gaussians: int = 1,
    seed: int = 0,
    name: str = "primitive",
    frame: str = "ee",
    units: Sequence[str] | None = None,
    max_iter: int = 100,
    time: str = "aligned",
    blend: str = "smooth",
) -> tuple[Primitive, FitReport]:
    """Batch-learn a primitive from ``demos`` (which share their columns).

    ``time``: ``aligned`` (default: DTW onto one axis, then EM on ``[t, s]``), ``scaled``
    (linear time scaling, then EM on ``[t, s]``) or ``raw`` (the papers' seconds and their EM on
    s with Viterbi temporal statistics); see ``kinteach.hmm.align``. ``blend``: ``smooth``
    (default) or ``eq1`` ([Lee2011] eq. 1 as printed), see ``kinteach.hmm.blend``.

    Raises InputError for too few samples for ``n_states`` or, in raw time, demos at different
    sample rates (aligned and scaled demos are resampled on one grid).
    """
    if not demos:
        raise InputError("no demonstrations given")
    if not 1 <= n_states <= MAX_STATES:
        raise InputError(f"--states must be in [1, {MAX_STATES}], got {n_states}")
    if not 1 <= n_gaussians <= 16:
        raise InputError(f"--gaussians must be in [1, 16], got {n_gaussians}")
    need = MIN_SAMPLES_PER_STATE * n_states
    for d in demos:
        if d.t.size < need:
            raise InputError(
                f"has {d.t.size} samples; {n_states} states need at least {need} "
                f"({MIN_SAMPLES_PER_STATE} per state)",
                path=d.source,
            )
    from kinteach.hmm.align import MODES, align_demos
    from kinteach.hmm.model import BLENDS

    if time not in MODES:
        raise InputError(f"--time must be one of {', '.join(MODES)}, got {time!r}")
    if blend not in BLENDS:
        raise InputError(f"--blend must be one of {', '.join(BLENDS)}, got {blend!r}")
    periods = [_period(d) for d in demos]
    ref = periods[0]
    for d, h in zip(demos, periods, strict=True):
        if time == "raw" and abs(h - ref) > RATE_TOLERANCE * ref:
            raise InputError(
                f"is sampled every {h:.6g} s but {Path(demos[0].source).name} every {ref:.6g} s; "
                "demos learned together must share their sample rate",
                path=d.source,
            )
    columns = demos[0].columns
    units = tuple(units) if units else default_units(columns)
    if len(units) != len(columns):
        raise InputError(f"--units has {len(units)} entries for {len(columns)} columns")
    rng = np.random.default_rng(seed)
    try:
        aligned = align_demos([(d.t - d.t[0], d.data) for d in demos], time)
        model, report = learn(
            list(aligned.sequences),
            n_states,
            n_gaussians,
            max_iter=max_iter,
            rng=rng,
            blend=blend,
            joint_time=time != "raw",
            **({} if time == "raw" else {"tol": ALIGNED_TOL}),
        )
    except ValueError as e:
        raise InputError(f"cannot learn from these demonstrations: {e}") from None
    provenance = {
        "command": "learn",
        "kinteach_version": __version__,
        "sources": [_source_entry(d) for d in demos],
        "columns": list(columns),
        "states": n_states,
        "gaussians": n_gaussians,
        "seed": seed,
        "time": aligned.provenance(),
        "blend": blend,
        "fit": _fit_summary(report),
    }
    prim = Primitive(
        model=model,
        dims=columns,
        frame=frame,
        units=units,
        name=name,
        revision=1,
        parent_sha256=None,
        provenance=provenance,
    )
    return prim, report


def _fit_summary(report: FitReport | RefineReport) -> dict:
    ll = report.log_likelihoods
    return {
        "iterations": int(report.iterations),
        "converged": bool(report.converged),
        "likelihood_fell": bool(report.fell),
        "log_likelihood": float(ll[-1]) if ll else None,
    }


def correction_window(demo: Demo) -> tuple[float, float] | None:
    """The time span (from the demo's start, s) in which a teacher interacted, or None.

    The hull of all masked samples: from the first to the last sample with mask True. A demo
    without a mask (a plain CSV) gives None: the whole demonstration counts as the correction.
    """
    if demo.mask is None:
        return None
    idx = np.flatnonzero(demo.mask)
    if idx.size == 0:
        raise InputError(
            "has no interaction (its mask is all false), so nothing was taught; "
            "pass --window all to refine from the whole demonstration",
            path=demo.source,
        )
    t = demo.t - demo.t[0]
    return float(t[idx[0]]), float(t[idx[-1]])


def _resample(demo: Demo, dt: float) -> tuple[np.ndarray, np.ndarray]:
    t = demo.t - demo.t[0]
    if abs(_period(demo) - dt) <= RATE_TOLERANCE * dt:
        return t, demo.data
    n = int(np.floor(t[-1] / dt + 1e-9)) + 1
    tq = np.arange(n) * dt  # (T',)
    X = np.column_stack([np.interp(tq, t, demo.data[:, k]) for k in range(demo.data.shape[1])])
    return tq, X


def refine_primitive(
    prim: Primitive,
    demo: Demo,
    *,
    eta: float,
    window: tuple[float, float] | str | None = "auto",
    dims: Sequence[str] | None = None,
    on_warning=None,
) -> tuple[Primitive, RefineReport]:
    """One incremental refinement of ``prim`` with ``demo`` and forgetting factor ``eta``.

    ``window``: ``(t0, t1)`` seconds, ``"all"`` (update every state), or ``"auto"`` (the demo's
    interaction mask, see ``correction_window``; no mask means the whole demo).
    ``dims``: the dims to update, by name or by frame (``r_hand`` means every ``r_hand.*``
    dim); the others keep their motion and tube (``kinteach.hmm.incremental.keep_dims``).
    None updates every dim.

    Time: a run log (``.mcap``) already lives on the primitive's clock; any other demo of a
    primitive learned on aligned (scaled) time is warped onto the primitive's axis by DTW to its
    generated mean (linear scaling), ``kinteach.hmm.align.align_to``; of a raw-time primitive it
    is used as recorded. ``on_warning(message)`` hears what does not fit the primitive (start
    far from the primitive's start, duration off by more than ``DURATION_WARN``, columns the
    primitive does not use) and what was done about it.
    """
    warn = on_warning or (lambda message: None)
    if not (isinstance(eta, (int, float)) and 0.0 <= eta <= 1.0):
        raise InputError(f"--eta must be in [0, 1], got {eta}")
    missing = [c for c in prim.dims if c not in demo.columns]
    if missing and str(demo.source).lower().endswith(".mcap") and Path(demo.source).is_file():
        # a run log read without the primitive holds one frame's x, y, z: read it again for
        # this primitive's dims (every frame of a multi-frame primitive, its orientation refs)
        from kinteach.record import read_run_demo

        demo = read_run_demo(demo.source, primitive=prim)
        missing = [c for c in prim.dims if c not in demo.columns]
    if missing:
        raise InputError(
            f"has no column {missing[0]!r} of the primitive's dims {list(prim.dims)}; "
            f"it has {list(demo.columns)}",
            path=demo.source,
        )
    extra = [c for c in demo.columns if c not in prim.dims]
    if extra:
        warn(f"{Path(demo.source).name}: columns {extra} are not dims of the primitive; ignored")
    d = demo.select(prim.dims)
    if window == "auto":
        win = correction_window(d)
    elif window == "all" or window is None:
        win = None
    else:
        t0, t1 = (float(v) for v in window)  # a (T0, T1) pair in s
        if not (np.isfinite(t0) and np.isfinite(t1) and 0 <= t0 < t1):
            raise InputError(f"--window must be T0:T1 with 0 <= T0 < T1, got {t0}:{t1}")
        win = (float(t0), float(t1))
    t, X = _resample(d, prim.model.dt)
    t, X, warp = _on_primitive_axis(prim, d, t, X, warn)
    if t.size < 2 * prim.model.n_states:
        raise InputError(
            f"has {t.size} samples; the primitive's {prim.model.n_states} states need at least "
            f"{2 * prim.model.n_states}",
            path=demo.source,
        )
    dim_mask = _dim_mask(prim, dims)
    try:
        model, report = refine(prim.model, t, X, eta=float(eta), window=win, dims=dim_mask)
    except ValueError as e:
        raise InputError(f"cannot refine with this demonstration: {e}", path=demo.source) from None
    # a primitive made in memory has no hash yet: the one its file would have
    parent_sha = prim.content_sha256 or primitive_to_doc(prim)["content_sha256"]
    provenance = {
        "command": "refine",
        "kinteach_version": __version__,
        "parent": {"name": prim.name, "revision": prim.revision, "sha256": parent_sha},
        "sources": [_source_entry(demo)],
        "columns": list(prim.dims),
        "states": prim.model.n_states,
        "gaussians": prim.model.n_gaussians,
        "eta": float(eta),
        "window": list(win) if win is not None else None,
        "updated_dims": [
            d for d, u in zip(prim.dims, dim_mask or [True] * len(prim.dims), strict=True) if u
        ],  # fmt: skip
        "updated_states": [int(i) for i in report.updated_states],
        "split_states": [int(i) for i in report.split_states],
        "time": {**_time_record(prim), "warps": [warp]},
        "blend": prim.model.blend,
        "fit": _fit_summary(report),
        **(
            {"orientation_reference": prim.provenance["orientation_reference"]}
            if "orientation_reference" in prim.provenance
            else {}
        ),
        "history": list(prim.provenance.get("history", []))
        + [{k: v for k, v in prim.provenance.items() if k not in ("history",)}],
    }
    new = Primitive(
        model=model,
        dims=prim.dims,
        frame=prim.frame,
        units=prim.units,
        name=prim.name,
        revision=prim.revision + 1,
        parent_sha256=parent_sha,
        provenance=provenance,
    )
    return new, report


#: A refinement demo whose duration differs from the primitive's by more than this fraction is
#: reported (it is still mapped onto the primitive's duration).
DURATION_WARN = 0.3
#: A refinement demo that starts farther than this from the primitive's start is reported
#: (dims' units: m for positions).
START_WARN = 0.05


def _time_record(prim: Primitive) -> dict:
    """The parent's time-axis record without its demos' warps (the child's are its own)."""
    time = prim.provenance.get("time")
    record = dict(time) if isinstance(time, Mapping) else {}
    record.pop("warps", None)
    return {**record, "mode": prim.time_axis}


def _on_primitive_axis(prim: Primitive, demo: Demo, t: np.ndarray, X: np.ndarray, warn):
    """(t, X, warp record) of a refinement demo on the primitive's time axis."""
    from kinteach.hmm.align import align_to

    mode = prim.time_axis
    gen = generate(prim.model)
    name = Path(demo.source).name
    T, T_demo = float(gen.t[-1]), float(t[-1] - t[0])
    if T > 0 and abs(T_demo / T - 1.0) > DURATION_WARN:
        warn(
            f"{name}: lasts {T_demo:.2f} s, the primitive {T:.2f} s (off by more than "
            f"{DURATION_WARN:.0%}); mapped onto the primitive's duration"
        )
    gap = float(np.linalg.norm(X[0] - gen.mean[0]))
    if gap > START_WARN:
        warn(
            f"{name}: starts {gap:.3g} from the primitive's start (more than {START_WARN}); "
            "refined as recorded"
        )
    if str(demo.source).lower().endswith(".mcap") or mode == "raw":
        return t, X, {"mode": "clock" if mode != "raw" else "raw"}
    grid, Xa, w = align_to(gen.mean, prim.model.dt, t, X, mode)
    return grid, Xa, {"mode": mode, **w.as_dict()}


def _dim_mask(prim: Primitive, names: Sequence[str] | None) -> list[bool] | None:
    """(D,) bool from dim names or frame names (InputError listing what is allowed)."""
    if names is None:
        return None
    frames = sorted({d.split(".", 1)[0] for d in prim.dims if "." in d})
    mask = [False] * len(prim.dims)
    for name in names:
        hits = [i for i, d in enumerate(prim.dims) if d == name or d.startswith(name + ".")]
        if not hits:
            raise InputError(
                f"--dims: {name!r} is neither a dim nor a frame of the primitive; dims: "
                f"{', '.join(prim.dims)}" + (f"; frames: {', '.join(frames)}" if frames else "")
            )
        for i in hits:
            mask[i] = True
    return mask


def generate_primitive(
    prim: Primitive,
    *,
    method: str = "continuous",
    dt: float | None = None,
    epsilon: float = 0.0,
    blend: str | None = None,
) -> Trajectory:
    """The generated trajectory of ``prim`` with its conditional variance and tube."""
    if method not in ("continuous", "duration"):
        raise InputError(f"--method must be 'continuous' or 'duration', got {method!r}")
    if dt is not None and not (0 < dt <= 10):
        raise InputError(f"--dt must be in (0, 10] s, got {dt}")
    if not (np.isfinite(epsilon) and epsilon >= 0):
        raise InputError(f"--epsilon must be >= 0, got {epsilon}")
    if blend not in (None, "smooth", "eq1"):
        raise InputError(f"--blend must be 'smooth' or 'eq1', got {blend!r}")
    if dt is not None:
        from kinteach.limits import check_generated_samples

        check_generated_samples(prim.model.means, prim.model.covariances, dt, None)
    return generate(prim.model, method=method, dt=dt, epsilon=epsilon, blend=blend)


def trajectory_csv(prim: Primitive, traj: Trajectory) -> bytes:
    """A generated trajectory as CSV: t, the dims, var_<dim>, tube_<dim> (docs/design.md 3.1)."""
    header = ["t", *prim.dims, *(f"var_{d}" for d in prim.dims), *(f"tube_{d}" for d in prim.dims)]
    table = np.column_stack([traj.t, traj.mean, traj.var, traj.tube])  # (T, 1+3D)
    buf = io.StringIO()
    buf.write(f"# kinteach {__version__} generate: {prim.name} rev {prim.revision}\n")
    buf.write(f"# primitive content_sha256 {prim.content_sha256}\n")
    buf.write(",".join(header) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.10g")
    return buf.getvalue().encode("utf-8")

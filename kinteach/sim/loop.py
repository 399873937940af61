"""The closed loop: MuJoCo physics, Pinocchio model, controller, teacher, observer, log.

Each 1 ms step k at sim time ``t = k dt`` runs these phases (each a method of ``_Loop``):

1. **sense**: ``mj_step1`` (MuJoCo's position and velocity stages for the current
   ``qpos``/``qvel``, so its kinematics -- ``xipos``, ``site_xpos`` -- belong to the state being
   controlled; after a full ``mj_step`` they lag ``qpos`` by one step, docs/design.md §6); read
   ``q, qd`` in Pinocchio order; ``pin.computeAllTerms`` (``Robot.dynamics()``'s on a robot
   with passive mimic joints) + ``pin.updateFramePlacements`` once;
2. **control**: ``tau = controller.step(t, q, qd)``, clamped to ``robot.tau_max``, into the
   actuators; the tracking errors against the references;
3. **teach**: the teacher's forces at the frames' points -> ``xfrc_applied`` (force, plus the
   moment ``r x F`` of the point's offset from the body CoM, :mod:`kinteach.sim.forces`);
4. **estimate**: the force observer steps with the applied torque;
5. **log** (at ``config.log_rate``, 100 Hz by default): the taught motion, clearance, warnings
   and the logged sample (:mod:`kinteach.sim.samples`);
6. **check** (every ``CHECK_EVERY`` steps): divergence, progress;

then ``mj_step2`` (acceleration and integration). /tf (every URDF link, for Foxglove's 3D
panel) is logged at ``TF_RATE_HZ`` = 25 Hz (every 4th sample at 100 Hz; at the log rate when
that is lower): a 3D view needs no more. A controller with a ``summary()`` method adds its keys
to the run summary (:mod:`kinteach.sim.summary`).

With the C kernels (``kinteach.native``) the loop's glue runs there: the torque limits into
``MjData.ctrl``, the tracking-error sums, the divergence pre-test, the teacher's forces into
``xfrc_applied`` and the logged poses. The choice is made once, when the loop is built.

Stops: divergence (NaN, runaway velocity, joint-limit blow-through; :mod:`kinteach.sim.monitor`)
writes the log with status ``diverged`` and raises ``DivergenceError`` (exit 3); Ctrl-C
(``KeyboardInterrupt``, also from the ``progress`` callback) closes the log readably with status
``interrupted`` and re-raises (the CLI exits 130).
"""

from __future__ import annotations

import math
import operator
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from kinteach.errors import DivergenceError
from kinteach.sim.alerts import RunAlerts
from kinteach.sim.clearance import ClearanceMonitor
from kinteach.sim.config import RunConfig, RunResult
from kinteach.sim.forces import ForceApplier
from kinteach.sim.monitor import CHECK_EVERY, DivergenceMonitor
from kinteach.sim.samples import SampleLog
from kinteach.sim.setup import RunSetup, prepare
from kinteach.sim.stats import InteractionWindows, TrackingError
from kinteach.sim.summary import RunStats, run_result

PROGRESS_EVERY = 100  # steps (a multiple of CHECK_EVERY) between progress calls (0.1 s sim)
TF_RATE_HZ = 25.0  # highest rate of /tf (every link, for Foxglove's 3D view); module docstring

Progress = Callable[[float, float], None]  # (t [s], duration [s])


def _index(idx: np.ndarray) -> slice | np.ndarray:
    """A slice when ``idx`` is contiguous (a view read costs less than fancy indexing)."""
    idx = np.asarray(idx, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0] + idx.size))
    return idx


@dataclass(frozen=True, slots=True)
class _Plant:
    """The simulator and the model of one run: MuJoCo's model and data, Pinocchio's, and the
    index maps between them (fixed for the run; the arrays they hold change every step)."""

    m: Any  # mujoco.MjModel
    d: Any  # mujoco.MjData
    pm: Any  # pinocchio.Model
    pd: Any  # pinocchio.Data (oMf: the frames' placements after sense)
    qpos: np.ndarray  # d.qpos, (nq_mj,)
    qvel: np.ndarray  # d.qvel
    ctrl: np.ndarray  # d.ctrl
    qi: slice | np.ndarray  # MuJoCo qpos indices of Pinocchio's q
    vi: slice | np.ndarray  # MuJoCo dof indices of Pinocchio's qd
    ai: slice | np.ndarray  # MuJoCo actuator indices of Pinocchio's tau
    nv: int  # Pinocchio's velocity dimension
    ctrl_view: np.ndarray | None  # d.ctrl[ai] as a view (ai a slice), for the kernels' clamp
    tau_max: np.ndarray  # (nv,) N m | N
    neg_tau_max: np.ndarray  # -tau_max
    compute_all_terms: Callable  # pin.computeAllTerms or the mimic-joint robot's own
    update_frames: Callable  # pin.updateFramePlacements
    frame_velocity: Callable  # pin.getFrameVelocity
    lwa: Any  # pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    mj_step1: Callable
    mj_step2: Callable
    bad_qacc: Any  # d.warning[mjWARN_BADQACC] (its .number counts MuJoCo's resets)


class _Reference(NamedTuple):
    """A driven frame's per-step reference table, held after its end."""

    name: str
    fid: int  # Pinocchio frame id
    P: list[list[float]]  # (K+1, 3) m, rows as lists
    kend: int  # K, the last row
    add: Callable  # its TrackingError.add


class _KernelSums(NamedTuple):
    """The same reference for the kernels' ``track_error``, with the sums it accumulates."""

    name: str
    P: np.ndarray  # (K+1, 3) m, C-contiguous
    p_view: np.ndarray  # the frame's translation in oMf (a view, current after sense)
    acc: np.ndarray  # (6,) n, sum of squares, max square, final position


@dataclass(frozen=True, slots=True)
class _Teaching:
    """The teacher's side of the run (``forces`` None: no teacher)."""

    forces: Callable | None  # Teacher.forces(t, points) -> list of forces
    applier: ForceApplier
    force_frames: tuple[str, ...]  # the frames the script acts on
    guides: tuple[tuple[str, int], ...]  # (frame, fid) of the guiding hands' frames
    start_pos: dict[str, np.ndarray]  # frame -> position at t = 0 [m] (filled at reset)
    window_add: Callable  # the run's InteractionWindows.add


class _Step:
    """The mutable state of the current step, as the phases hand it on."""

    __slots__ = ("k", "t", "logging", "q", "qd", "tau", "ref_now", "norms", "last_forces")

    def __init__(self, nv: int) -> None:
        self.k = 0
        self.t = 0.0  # s
        self.logging = False  # a log-rate step
        self.q = self.qd = self.tau = np.zeros(nv)  # Pinocchio order; tau commanded, clamped
        self.ref_now: dict[str, list[float]] = {}  # frame -> reference position now [m]
        self.norms: dict[str, float] = {}  # frame -> |applied force| [N]
        self.last_forces: list = []  # the teacher's forces behind ``norms``


def _same(a: list, b: list) -> bool:
    """Whether two force lists hold the same objects (the Teacher repeats unchanged forces)."""
    return len(a) == len(b) and all(map(operator.is_, a, b))


class _Loop:
    """One run: built from a prepared setup, ``run`` drives the phases."""

    def __init__(self, setup: RunSetup, log: Any, progress: Progress | None) -> None:
        import mujoco
        import pinocchio as pin

        from kinteach import native

        self.setup, self.log, self.progress = setup, log, progress
        self.controller, self.estimator = setup.controller, setup.estimator
        cfg, robot, mj = setup.config, setup.robot, setup.mj
        m = mj.model
        self.d = d = mujoco.MjData(m)
        mj.set_state(d, setup.q0, np.zeros(setup.pin_model.nv))  # at rest at q0
        mujoco.mj_forward(m, d)
        ai = _index(mj.actuator_index)
        compute_all_terms = pin.computeAllTerms
        if getattr(robot, "passive_joints", ()):  # mimic joints: Pinocchio's refuses them
            compute_all_terms = robot.dynamics().compute_all_terms
        kern = native.kernels()  # None: the loop's glue in Python
        tau_max = np.asarray(robot.tau_max, dtype=float)
        self.plant = _Plant(
            m, d, setup.pin_model, setup.pin_data, d.qpos, d.qvel, d.ctrl,
            _index(mj.qpos_index), _index(mj.dof_index), ai, setup.pin_model.nv,
            d.ctrl[ai] if kern is not None and isinstance(ai, slice) else None,
            tau_max, -tau_max, compute_all_terms, pin.updateFramePlacements,
            pin.getFrameVelocity, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            mujoco.mj_step1, mujoco.mj_step2, d.warning[mujoco.mjtWarning.mjWARN_BADQACC],
        )  # fmt: skip
        self.stats = RunStats(
            errors={dfr.name: TrackingError() for dfr in setup.driven},
            windows=InteractionWindows(cfg.f_interaction),
            clearance=ClearanceMonitor(m, dict(getattr(mj, "obstacle_geom", {}) or {})),
            alerts=RunAlerts(f_i=cfg.f_interaction),
        )
        self.references = tuple(
            _Reference(dfr.name, dfr.fid, (P := dfr.reference.table[0]).tolist(), P.shape[0] - 1,
                       self.stats.errors[dfr.name].add)
            for dfr in setup.driven
        )  # fmt: skip
        oMf = setup.pin_data.oMf
        self.kernel_sums = tuple(
            _KernelSums(dfr.name, np.ascontiguousarray(dfr.reference.table[0], dtype=float),
                        oMf[dfr.fid].translation, np.zeros(6))
            for dfr in setup.driven
        )  # fmt: skip
        script = setup.teach_script
        frames = tuple(script.frames) if script is not None else ()
        link_of = {n: robot.frames.get(n, n) for n in frames}
        guides = dict.fromkeys(g.frame for g in (script.guides if script is not None else ()))
        self.teaching = _Teaching(
            forces=setup.teacher.forces if setup.teacher is not None else None,
            applier=ForceApplier({n: int(mj.link_body[link_of[n]]) for n in frames},
                                 {n: int(mj.link_site[link_of[n]]) for n in frames}),
            force_frames=frames,
            guides=tuple((n, setup.frame_ids[n]) for n in guides),
            start_pos={},
            window_add=self.stats.windows.add,
        )  # fmt: skip
        self.monitor = DivergenceMonitor(robot.joint_names, robot.q_min, robot.q_max, robot.v_max)
        tf_every = max(1, round(cfg.log_rate / TF_RATE_HZ))  # TF_RATE_HZ, the log rate if lower
        self.samples = None if log is None else SampleLog(
            setup, log, self.teaching.applier, tuple(dict.fromkeys(frames)), tf_every, kern
        )  # fmt: skip
        self.kernels = kern
        self.needs_contact = bool(getattr(setup.controller, "needs_contact", False))
        # the one choice of form: the kernels' glue or the same steps in numpy
        self.control = self._control_kernels if kern is not None else self._control_numpy
        self.state_ok = kern.state_ok if kern is not None else None

    # -- the phases ---------------------------------------------------------------------------
    def sense(self, st: _Step) -> None:
        """Reads MuJoCo's state; writes ``st.q``, ``st.qd`` and Pinocchio's data for them (the
        dynamics terms, ``oMf``), after MuJoCo's position and velocity stages (``mj_step1``)."""
        p = self.plant
        p.mj_step1(p.m, p.d)
        st.q = q = p.qpos[p.qi].copy()
        st.qd = qd = p.qvel[p.vi].copy()
        p.compute_all_terms(p.pm, p.pd, q, qd)
        p.update_frames(p.pm, p.pd)

    def _control_numpy(self, st: _Step) -> None:
        """control: reads ``st.t, st.q, st.qd``; writes ``st.tau`` (clamped to the torque
        limits) into ``MjData.ctrl``, ``st.ref_now`` and the tracking errors."""
        p = self.plant
        tau = np.minimum(np.maximum(self.controller.step(st.t, st.q, st.qd), p.neg_tau_max),
                         p.tau_max)  # fmt: skip
        p.ctrl[p.ai] = tau
        st.tau = tau
        k = st.k
        oMf = p.pd.oMf
        ref_now = {}
        for name, fid, P, kend, add in self.references:
            r = P[k if k < kend else kend]
            ref_now[name] = r
            p0, p1, p2 = oMf[fid].translation.tolist()
            add(p0, p1, p2, r[0], r[1], r[2])
        st.ref_now = ref_now

    def _control_kernels(self, st: _Step) -> None:
        """control with the kernels: as ``_control_numpy``; the tracking sums stay in
        ``kernel_sums`` until the end, ``st.ref_now`` is renewed only when logged or guided."""
        p = self.plant
        kern = self.kernels
        assert kern is not None  # chosen in __init__ only with the kernels
        tau = np.empty(p.nv)
        kern.clamp_into(self.controller.step(st.t, st.q, st.qd), p.tau_max, tau, p.ctrl_view)
        if p.ctrl_view is None:
            p.ctrl[p.ai] = tau
        st.tau = tau
        k = st.k
        track_error = kern.track_error
        for _name, P, p_view, acc in self.kernel_sums:
            track_error(P, k, p_view, acc)
        if st.logging or self.teaching.guides:
            st.ref_now = {r.name: r.P[k if k < r.kend else r.kend] for r in self.references}

    def teach(self, st: _Step) -> None:
        """Reads ``st.t``, ``st.ref_now`` and the guided frames' poses and velocities; writes
        the teacher's forces into ``MjData.xfrc_applied``, ``st.norms`` and the interaction
        windows."""
        tg = self.teaching
        points = None
        if tg.guides:
            p = self.plant
            oMf = p.pd.oMf
            points = {}
            for name, fid in tg.guides:
                ref = st.ref_now.get(name)
                points[name] = (
                    oMf[fid].translation,
                    p.frame_velocity(p.pm, p.pd, fid, p.lwa).linear,
                    tg.start_pos[name] if ref is None else ref,
                )
        assert tg.forces is not None  # run() calls teach only with a teacher
        forces = tg.forces(st.t, points)
        if forces or st.last_forces:
            tg.applier.write(self.d, forces)
            if not _same(forces, st.last_forces):  # norms depend on the forces only
                st.norms = tg.applier.norms()
                st.last_forces = forces
        t, norms = st.t, st.norms
        for name in tg.force_frames:
            tg.window_add(t, name, norms.get(name, 0.0))

    def estimate(self, st: _Step) -> None:
        """Reads ``st.q, st.qd, st.tau`` and Pinocchio's data; steps the force observer (its
        contact resolution on logged steps, or every step for a controller that needs it)."""
        est = self.estimator
        assert est is not None  # run() calls estimate only with an estimator
        est.step(st.q, st.qd, st.tau, self.plant.pd, st.logging or self.needs_contact)

    def log_sample(self, st: _Step) -> None:
        """Reads the step's state; writes the taught motion, clearance, warnings and the logged
        sample (on log-rate steps)."""
        stats, f_i = self.stats, self.setup.config.f_interaction
        name = self.setup.driven[0].name
        p0, p1, p2 = self.plant.pd.oMf[self.setup.driven[0].fid].translation.tolist()
        norms = st.norms
        stats.taught.t.append(st.t)
        stats.taught.positions.append((p0, p1, p2))
        stats.taught.interaction.append(int(any(v > f_i for v in norms.values())))
        stats.clearance.update(self.d)
        if self.samples is not None:
            self.samples.write(st.t, st.q, st.qd, st.tau, st.ref_now, norms)
        r = st.ref_now.get(name)
        if r is not None:
            f_est = self.estimator.telemetry().get("f") if self.estimator is not None else None
            stats.alerts.sample(
                st.t,
                name,
                math.dist((p0, p1, p2), tuple(r)),
                0.0 if f_est is None else float(np.linalg.norm(f_est)),
                max(norms.values(), default=0.0),
            )

    def check(self, st: _Step) -> str | None:
        """Reads ``st.q, st.qd`` and MuJoCo's warnings; returns the divergence's cause, or None
        (then calls ``progress`` every ``PROGRESS_EVERY`` steps)."""
        mon, bad_qacc = self.monitor, self.plant.bad_qacc
        ok = self.state_ok  # the kernels' quick test of a sane state; None: the full check
        if ok is None or not (
            ok(st.q, st.qd, mon.lo, mon.hi, mon.vlim) and bad_qacc.number <= mon.warnings_seen
        ):
            div = mon.check(st.t, st.q, st.qd, bad_qacc.number)
            if div is not None:
                return div.cause
        if self.progress is not None and st.k % PROGRESS_EVERY == 0:
            self.progress(st.t, self.setup.duration)
        return None

    # -- the driver ---------------------------------------------------------------------------
    def run(self) -> RunResult:
        """Resets the controller and steps the phases to the end, a divergence or Ctrl-C."""
        p, cfg = self.plant, self.setup.config
        self.controller.reset(0.0, p.qpos[p.qi].copy(), p.qvel[p.vi].copy())
        for name in self.teaching.force_frames:
            fid = self.setup.frame_ids[name]
            self.teaching.start_pos[name] = p.pd.oMf[fid].translation.copy()
        st = _Step(p.nv)
        status, cause = "ok", None
        # bound once: at 1 kHz the attribute lookups would cost more than the calls
        sense, control, log_sample, check = self.sense, self.control, self.log_sample, self.check
        teach = self.teach if self.teaching.forces is not None else None
        estimate = self.estimate if self.estimator is not None else None
        mj_step2, m, d = p.mj_step2, p.m, p.d
        dt, log_every, steps = cfg.dt, cfg.log_every, self.setup.steps
        t0_wall = time.perf_counter()
        try:
            for k in range(steps):
                st.k, st.t, st.logging = k, k * dt, k % log_every == 0
                sense(st)
                control(st)
                if teach is not None:
                    teach(st)
                if estimate is not None:
                    estimate(st)
                if st.logging:
                    log_sample(st)
                if k % CHECK_EVERY == 0 and (cause := check(st)) is not None:
                    status = "diverged"
                    break
                mj_step2(m, d)
            else:
                st.k = steps
        except KeyboardInterrupt:
            status, cause = "interrupted", f"interrupted by the user at t = {st.k * dt:.3f} s"
        except (ArithmeticError, np.linalg.LinAlgError) as e:
            # a numeric breakdown (an SVD that cannot converge on NaN) between two monitor
            # checks is the divergence the next check would report; with a finite state it is
            # a bug and propagates
            if np.all(np.isfinite(p.qpos[p.qi])) and np.all(np.isfinite(p.qvel[p.vi])):
                raise
            status = "diverged"
            cause = f"non-finite state at t = {st.k * dt:.3f} s (the controller stopped: {e})"
        return self._finish(status, cause, st.k, time.perf_counter() - t0_wall)

    def _finish(self, status: str, cause: str | None, steps: int, wall: float) -> RunResult:
        """The result; the log closed with the summary; the stop's exception raised."""
        for name, _P, _p, acc in self.kernel_sums if self.kernels is not None else ():
            self.stats.errors[name].set_sums(*acc.tolist())  # the kernels' sums
        result = run_result(self.setup, self.stats, status, cause, steps, wall)
        if self.log is not None:
            self.log.summary({k: v for k, v in result.summary.items() if k != "realtime_factor"})
            self.log.close(status)
        if status == "diverged":
            err = DivergenceError(f"simulation diverged: {cause}")
            err.result = result
            raise err
        if status == "interrupted":
            raise KeyboardInterrupt(cause)
        return result


def simulate(
    config: RunConfig | RunSetup, log: Any | None = None, progress: Progress | None = None
) -> RunResult:
    """Run the closed loop (see the module docstring).

    Args:
        config: a ``RunConfig`` (resolved here with ``prepare``) or an already prepared setup.
        log: a ``kinteach.record.RunLogWriter`` (open), or None for no log. ``simulate`` writes
            the summary and closes it with the run's status.
        progress: called as ``progress(t, duration)`` every 0.1 s of sim time.

    Returns:
        The ``RunResult`` of a completed run.

    Raises:
        InputError: bad inputs (only when given a ``RunConfig``).
        DivergenceError: the run diverged (the log is closed with status ``diverged``; the
            result is attached as ``error.result``).
        KeyboardInterrupt: Ctrl-C (the log is closed with status ``interrupted``).
    """
    setup = prepare(config) if isinstance(config, RunConfig) else config
    return _Loop(setup, log, progress).run()

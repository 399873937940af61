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
from typing import Any

import numpy as np

from kinteach.errors import DivergenceError
from kinteach.sim.alerts import RunAlerts
from kinteach.sim.clearance import ClearanceMonitor
from kinteach.sim.config import RunConfig, RunResult
from kinteach.sim.loopstate import StepState, build_plant, build_references, build_teaching
from kinteach.sim.monitor import CHECK_EVERY, DivergenceMonitor
from kinteach.sim.samples import SampleLog
from kinteach.sim.setup import RunSetup, prepare
from kinteach.sim.stats import InteractionWindows, TrackingError
from kinteach.sim.summary import RunStats, run_result

PROGRESS_EVERY = 100  # steps (a multiple of CHECK_EVERY) between progress calls (0.1 s sim)
TF_RATE_HZ = 25.0  # highest rate of /tf (every link, for Foxglove's 3D view); module docstring

Progress = Callable[[float, float], None]  # (t [s], duration [s])


def _same(a: list, b: list) -> bool:
    """Whether two force lists hold the same objects (the Teacher repeats unchanged forces)."""
    return a is b or (len(a) == len(b) and all(map(operator.is_, a, b)))


class _Loop:
    """One run: built from a prepared setup, ``run`` drives the phases."""

    clamp_into: Callable[..., None]  # kinteach.native's (set only with the kernels)
    track_error: Callable[..., None]

    def __init__(self, setup: RunSetup, log: Any, progress: Progress | None) -> None:
        from kinteach import native

        self.setup, self.log, self.progress = setup, log, progress
        self.controller, self.estimator = setup.controller, setup.estimator
        cfg = setup.config
        kern = native.kernels()  # None: the loop's glue in Python
        self.plant = build_plant(setup, kern)
        self.d = self.plant.d
        self.stats = RunStats(
            errors={dfr.name: TrackingError() for dfr in setup.driven},
            windows=InteractionWindows(cfg.f_interaction),
            clearance=ClearanceMonitor(
                self.plant.m, dict(getattr(setup.mj, "obstacle_geom", {}) or {})
            ),
            alerts=RunAlerts(f_i=cfg.f_interaction),
        )
        self.references, self.kernel_sums = build_references(setup, self.stats.errors)
        # the taught motion's frame (the first driven one) and its position, a view into oMf
        self.taught_frame = (
            setup.driven[0].name,
            self.plant.pd.oMf[setup.driven[0].fid].translation,
        )
        self.teaching = build_teaching(setup, self.stats.windows.add)
        frames = self.teaching.force_frames
        robot = setup.robot
        self.monitor = DivergenceMonitor(robot.joint_names, robot.q_min, robot.q_max, robot.v_max)
        tf_every = max(1, round(cfg.log_rate / TF_RATE_HZ))  # TF_RATE_HZ, the log rate if lower
        self.samples = None if log is None else SampleLog(
            setup, log, self.teaching.applier, tuple(dict.fromkeys(frames)), tf_every, kern
        )  # fmt: skip
        self.kernels = kern
        self.needs_contact = bool(getattr(setup.controller, "needs_contact", False))
        # the one choice of form: the kernels' glue or the same steps in numpy
        self.control = self._control_kernels if kern is not None else self._control_numpy
        self.state_ok = kern.state_ok if kern is not None else None  # None: the full check
        if kern is not None:  # the kernels' functions _control_kernels calls
            self.clamp_into, self.track_error = kern.clamp_into, kern.track_error

    # -- the phases ---------------------------------------------------------------------------
    def sense(self, st: StepState) -> None:
        """Reads MuJoCo's state; writes ``st.q``, ``st.qd`` and Pinocchio's data for them (the
        dynamics terms, ``oMf``), after MuJoCo's position and velocity stages (``mj_step1``)."""
        p = self.plant
        p.mj_step1()
        st.q = q = p.qpos[p.qi].copy()
        st.qd = qd = p.qvel[p.vi].copy()
        p.dynamics(q, qd)
        p.place_frames()

    def _control_numpy(self, st: StepState) -> None:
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

    def _control_kernels(self, st: StepState) -> None:
        """control with the kernels: as ``_control_numpy``; the tracking sums stay in
        ``kernel_sums`` until the end, ``st.ref_now`` is renewed only when logged or guided."""
        p = self.plant
        tau = np.empty(p.nv)
        self.clamp_into(self.controller.step(st.t, st.q, st.qd), p.tau_max, tau, p.ctrl_view)
        if p.ctrl_view is None:
            p.ctrl[p.ai] = tau
        st.tau = tau
        k = st.k
        track_error = self.track_error
        for _name, P, p_view, acc in self.kernel_sums:
            track_error(P, k, p_view, acc)
        if st.logging or self.teaching.guides:
            st.ref_now = {r.name: r.P[k if k < r.kend else r.kend] for r in self.references}

    def teach(self, st: StepState) -> None:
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

    def estimate(self, st: StepState) -> None:
        """Reads ``st.q, st.qd, st.tau`` and Pinocchio's data; steps the force observer (its
        contact resolution on logged steps, or every step for a controller that needs it)."""
        est = self.estimator
        assert est is not None  # run() calls estimate only with an estimator
        est.step(st.q, st.qd, st.tau, self.plant.pd, st.logging or self.needs_contact)

    def log_sample(self, st: StepState) -> None:
        """Reads the step's state; writes the taught motion, clearance, warnings and the logged
        sample (on log-rate steps)."""
        stats, f_i = self.stats, self.setup.config.f_interaction
        name, p_view = self.taught_frame
        p0, p1, p2 = p_view.tolist()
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
                0.0 if f_est is None else math.hypot(*f_est.tolist()),
                max(norms.values(), default=0.0),
            )

    def check(self, st: StepState) -> str | None:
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
        st = StepState(p.nv)
        status, cause = "ok", None
        # bound once: at 1 kHz the attribute lookups would cost more than the calls
        sense, control, log_sample, check = self.sense, self.control, self.log_sample, self.check
        teach = self.teach if self.teaching.forces is not None else None
        estimate = self.estimate if self.estimator is not None else None
        mj_step2 = p.mj_step2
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
                mj_step2()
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

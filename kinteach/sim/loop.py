"""The closed loop: MuJoCo physics, Pinocchio model, controller, teacher, observer, log.

Each 1 ms step k at sim time ``t = k dt``:

1. ``mj_step1``: MuJoCo's position and velocity stages for the current ``qpos``/``qvel``, so its
   kinematics (``xipos``, ``site_xpos``) belong to the state being controlled (after a full
   ``mj_step`` they lag ``qpos`` by one step, docs/design.md §6);
2. read ``q, qd`` in Pinocchio order; ``pin.computeAllTerms`` (``Robot.dynamics()``'s on a robot
   with passive mimic joints) + ``pin.updateFramePlacements`` once;
3. ``tau = controller.step(t, q, qd)``, clamped to ``robot.tau_max``;
4. teacher forces at the frames' points -> ``xfrc_applied`` (force, plus the moment ``r x F`` of
   the point's offset from the body CoM, :mod:`kinteach.sim.forces`);
5. the force observer steps with the applied torque;
6. torque into the actuators, ``mj_step2`` (acceleration and integration).

Logged at ``config.log_rate`` (100 Hz by default): /joint_states, /frames, /wrench (applied,
estimated), /interaction, and TTC/tube telemetry when the controller has it
(``telemetry()["ttc_weights"]``/``["ttc_definition"]`` -> /ttc; ``telemetry()["tube"]`` =
``{frame: (dev_t [m], radius_t [m], dev_r [rad] | None, radius_r [rad] | None)}`` -> /tube). A
controller with a ``summary()`` method adds its keys to the run summary. /tf (every URDF link,
for Foxglove's 3D panel) is logged at ``TF_RATE_HZ`` = 25 Hz (every 4th sample at 100 Hz; at
the log rate when that is lower): a 3D view needs no more, and each /tf message formats 7
floats per link (~45 us for the LWR's 9 links, ~130 us for justin19's 26, in the log process).
/frames keeps the named frames' poses at the full log rate.

With the C kernels (``kinteach.native``) the loop's glue runs there: the torque limits into
``MjData.ctrl``, the tracking-error sums, the divergence test, the teacher's forces into
``xfrc_applied`` and the logged poses; /frames and /wrench go to the writer as flat lists
(``frames_flat``, ``wrench_flat``). Without them the same steps run in Python.
The per-step statistics (tracking errors, interaction windows) use every step.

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
from kinteach.sim.forces import ForceApplier
from kinteach.sim.monitor import CHECK_EVERY, DivergenceMonitor
from kinteach.sim.setup import RunSetup, prepare
from kinteach.sim.stats import InteractionWindows, TrackingError

PROGRESS_EVERY = (
    100  # steps (a multiple of CHECK_EVERY) between two progress callbacks (0.1 s of sim time)
)

TF_RATE_HZ = 25.0  # highest rate of /tf (every link, for Foxglove's 3D view); module docstring
_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False

Progress = Callable[[float, float], None]  # (t [s], duration [s])


def _index(idx: np.ndarray) -> slice | np.ndarray:
    """A slice when ``idx`` is contiguous (a view read costs less than fancy indexing)."""
    idx = np.asarray(idx, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0] + idx.size))
    return idx


def _quat_wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, scalar math)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        return (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    if r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    if r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        return ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)


class _Loop:
    """One run's mutable state; ``run`` is the hot loop."""

    def __init__(self, setup: RunSetup, log: Any, progress: Progress | None) -> None:
        import mujoco

        self.mujoco = mujoco
        self.s = setup
        self.log = log
        self.progress = progress
        self.cfg: RunConfig = setup.config
        robot = setup.robot
        mj = setup.mj
        self.m = mj.model
        self.d = mujoco.MjData(self.m)
        self.qi = _index(mj.qpos_index)
        self.vi = _index(mj.dof_index)
        self.ai = _index(mj.actuator_index)
        self.names = tuple(robot.joint_names)
        self.tau_max = np.asarray(robot.tau_max, dtype=float)
        nv = setup.pin_model.nv
        self.nv = nv
        # start at rest at q0
        mj.set_state(self.d, setup.q0, np.zeros(nv))
        mujoco.mj_forward(self.m, self.d)
        # teacher force application
        frames = setup.teach_script.frames if setup.teach_script is not None else ()
        self.force_frames = tuple(frames)
        link_of = {n: robot.frames.get(n, n) for n in frames}
        self.applier = ForceApplier(
            {n: int(mj.link_body[link_of[n]]) for n in frames},
            {n: int(mj.link_site[link_of[n]]) for n in frames},
        )
        self.monitor = DivergenceMonitor(self.names, robot.q_min, robot.q_max, robot.v_max)
        self.clearance = ClearanceMonitor(self.m, dict(getattr(mj, "obstacle_geom", {}) or {}))
        self.errors = {d.name: TrackingError() for d in setup.driven}
        self.windows = InteractionWindows(self.cfg.f_interaction)
        self.interaction_frames = tuple(dict.fromkeys([*self.force_frames]))
        guides = setup.teach_script.guides if setup.teach_script is not None else ()
        self.guide_frames = tuple(dict.fromkeys(g.frame for g in guides))
        # per-step reference tables (K+1, 3), held after their end
        self.ref_tables = []
        for dfr in setup.driven:
            P = dfr.reference.table[0]
            add = self.errors[dfr.name].add
            self.ref_tables.append((dfr.name, dfr.fid, P.tolist(), P.shape[0] - 1, add))
        from kinteach import native

        self.kernels = native.kernels()  # None: the loop's glue in Python
        # with the kernels: (name, P (K+1, 3) C-contiguous, oMf translation view, acc (6,))
        self.track_tables = [
            (dfr.name, np.ascontiguousarray(dfr.reference.table[0], dtype=float),
             setup.pin_data.oMf[dfr.fid].translation, np.zeros(6))
            for dfr in setup.driven
        ]  # fmt: skip
        import pinocchio as pin

        self.link_fids = [
            (setup.pin_model.frames[i].name, i)
            for i in range(setup.pin_model.nframes)
            if setup.pin_model.frames[i].type == pin.FrameType.BODY
        ]
        self.link_names = tuple(n for n, _ in self.link_fids)
        self.link_ids = tuple(i for _, i in self.link_fids)
        self.frame_items = tuple(setup.frame_ids.items())
        # (translation, rotation) views into data.oMf (updated in place) for poses_xyzquat
        oMf = setup.pin_data.oMf
        self.frame_views = tuple((oMf[f].translation, oMf[f].rotation) for _, f in self.frame_items)
        self.link_views = tuple((oMf[f].translation, oMf[f].rotation) for f in self.link_ids)
        self._frame_poses = np.zeros((len(self.frame_views), 7))
        # /frames' order (sorted names) over frame_items' rows, for the flat fast path
        self._frame_order = sorted(
            ((i, name) for i, (name, _f) in enumerate(self.frame_items)), key=lambda e: e[1]
        )
        self._flat_log = log is not None and hasattr(log, "frames_flat")
        self._sorted_views = tuple(self.frame_views[i] for i, _name in self._frame_order)
        self._frames_pattern: tuple | None = None  # which references were None last sample
        self._frames_layout: tuple = ()
        self._link_poses = np.zeros((len(self.link_views), 7))
        self._xyzquat = pin.SE3ToXYZQUAT  # (7,) x y z qx qy qz qw of an SE3
        self._zero_nv = np.zeros(nv)
        self._ref_quats: dict[str, tuple[list, tuple]] = {}  # frame -> (R_ref rows, quat)
        # /tf every tf_every logged samples: TF_RATE_HZ at most, the log rate if lower
        self.tf_every = max(1, round(self.cfg.log_rate / TF_RATE_HZ))
        self.start_pos = {}
        self.alerts = RunAlerts(f_i=self.cfg.f_interaction)
        self.taught_t: list[float] = []
        self.taught_p: list[tuple[float, float, float]] = []
        self.taught_m: list[int] = []

    # -- logging ------------------------------------------------------------------------------
    def _log_sample(self, t, q, qd, tau, ref_now, norms, est, tf) -> None:
        log = self.log
        if log is None:
            return
        oMf = self.s.pin_data.oMf
        xyzquat = self._xyzquat
        log.joint_state(t, self.names, q, qd, tau)
        tel = self.s.controller.telemetry() or {}
        tel_ref = tel.get("ref") or {}
        kern = self.kernels
        flat = self._flat_log
        if flat and kern is not None:
            rows = None  # frames_views reads the poses itself
        elif kern is not None:  # every frame's x y z qx qy qz qw in one call
            kern.poses_xyzquat(self.frame_views, self._frame_poses)
            rows = self._frame_poses.tolist()
        else:
            rows = [xyzquat(oMf[fid]).tolist() for _name, fid in self.frame_items]
        if flat and kern is not None:  # poses, references and quaternions packed in C
            refs = tuple(ref_now.get(name) for _i, name in self._frame_order)
            R_refs = tuple(
                tel_ref[name][1] if name in tel_ref else None for _i, name in self._frame_order
            )
            pattern = tuple(r is None for r in refs) + tuple(R is None for R in R_refs)
            if pattern != self._frames_pattern:
                self._frames_pattern = pattern
                self._frames_layout = tuple(
                    (name, 3, 4, -1 if r is None else 3, -1 if R is None else 4)
                    for (_i, name), r, R in zip(self._frame_order, refs, R_refs, strict=True)
                )
            log.frames_views(t, self._frames_layout, self._sorted_views, refs, R_refs)
        elif flat:  # one flat list in the sorted-name order /frames keeps (writer.frames_flat)
            assert rows is not None  # None only on the kernels' path above
            vals: list[float] = []
            layout = []
            for i, name in self._frame_order:  # (without the kernels: see frames_views)
                x, y, z, qx, qy, qz, qw = rows[i]
                vals += (x, y, z, qw, qx, qy, qz)
                r = ref_now.get(name)
                R_ref = tel_ref[name][1] if name in tel_ref else None
                if r is not None:
                    vals += r
                if R_ref is not None:
                    vals += self._ref_quat(name, R_ref)
                layout.append((name, 3, 4, -1 if r is None else len(r), -1 if R_ref is None else 4))
            log.frames_flat(t, tuple(layout), vals)
        else:
            assert rows is not None
            frames = {}
            for (name, _fid), (x, y, z, qx, qy, qz, qw) in zip(self.frame_items, rows, strict=True):
                R_ref = tel_ref[name][1] if name in tel_ref else None
                ref_quat = None if R_ref is None else self._ref_quat(name, R_ref)
                frames[name] = ([x, y, z], [qw, qx, qy, qz], ref_now.get(name), ref_quat)
            log.frames(t, frames)
        if tf:
            if kern is not None:
                poses = self._link_poses
                kern.poses_xyzquat(self.link_views, poses)
            else:
                poses = [xyzquat(oMf[fid]) for fid in self.link_ids]  # (n,) of (7,)
            log.transforms_xyzquat(t, "world", self.link_names, poses)
        etel = est.telemetry() if est is not None else {}
        tau_e = etel.get("tau_ext", self._zero_nv)
        f_e = etel.get("f", _ZERO3)
        if flat:
            vals = []
            items = []
            for fr, p0, p1, p2, F0, F1, F2 in self.applier._written():
                vals += (F0, F1, F2, p0, p1, p2)
                items.append((fr, None, 3, 3))
            tl, fl = tau_e.tolist(), f_e.tolist()
            vals += tl
            vals += fl
            log.wrench_flat(t, tuple(items), vals, len(tl), len(fl), etel.get("contact_link"))
        else:
            log.wrench(
                t,
                applied=self.applier.applied_dicts(),
                tau_ext_est=tau_e,
                f_est=f_e,
                contact_link=etel.get("contact_link"),
            )
        f_i = self.cfg.f_interaction
        for frame in self.interaction_frames:
            f = norms.get(frame, 0.0)
            log.interaction(t, frame, f > f_i, f)
        if "ttc_weights" in tel:
            log.ttc(t, str(tel.get("ttc_definition", "")), tel["ttc_weights"])
        tube = tel.get("tube")
        if tube:
            if flat:
                log.tubes(t, [(frame, *v) for frame, v in tube.items()])
            else:
                for frame, (dev_t, rad_t, dev_r, rad_r) in tube.items():
                    log.tube(t, frame, dev_t, rad_t, dev_r, rad_r)

    def _ref_quat(self, name: str, R_ref: np.ndarray) -> tuple[float, float, float, float]:
        """``_quat_wxyz(R_ref)``, recomputed only when R_ref's values change (usually held)."""
        R = R_ref.tolist()
        hit = self._ref_quats.get(name)
        if hit is not None and hit[0] == R:
            return hit[1]
        quat = _quat_wxyz(R_ref)
        self._ref_quats[name] = (R, quat)
        return quat

    # -- the loop -----------------------------------------------------------------------------
    def run(self) -> RunResult:
        import pinocchio as pin

        mujoco = self.mujoco
        m, d = self.m, self.d
        s = self.s
        pm, pd = s.pin_model, s.pin_data
        ctrl = s.controller
        est = s.estimator
        teacher = s.teacher
        dt = self.cfg.dt
        steps = s.steps
        log_every = self.cfg.log_every
        qi, vi, ai = self.qi, self.vi, self.ai
        tau_max = self.tau_max
        neg_tau_max = -tau_max
        qpos, qvel, dctrl = d.qpos, d.qvel, d.ctrl
        computeAllTerms = pin.computeAllTerms
        if getattr(s.robot, "passive_joints", ()):  # mimic joints: Pinocchio's refuses them
            computeAllTerms = s.robot.dynamics().compute_all_terms
        updateFramePlacements = pin.updateFramePlacements
        getFrameVelocity = pin.getFrameVelocity
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        mj_step1, mj_step2 = mujoco.mj_step1, mujoco.mj_step2
        minimum, maximum = np.minimum, np.maximum
        oMf = pd.oMf
        ref_tables = self.ref_tables
        windows = self.windows
        applier = self.applier
        force_frames = self.force_frames
        guide_frames = self.guide_frames
        fid_of = s.frame_ids
        primary = s.driven[0]
        p_name, p_fid = primary.name, primary.fid
        f_i = self.cfg.f_interaction
        taught_t, taught_p, taught_m = self.taught_t, self.taught_p, self.taught_m
        progress = self.progress
        bad_qacc = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        needs_contact = bool(getattr(ctrl, "needs_contact", False))
        tau = np.zeros(self.nv)
        status, cause = "ok", None
        norms: dict[str, float] = {}
        ctrl.reset(0.0, qpos[qi].copy(), qvel[vi].copy())
        for name in force_frames:
            self.start_pos[name] = oMf[fid_of[name]].translation.copy()
        start_pos = self.start_pos
        tf_every = self.tf_every
        samples = 0  # logged samples so far
        last_forces: list = []  # the teacher's forces behind ``norms``
        clearance_update = self.clearance.update
        log_sample = self._log_sample
        monitor_check = self.monitor.check
        teacher_forces = teacher.forces if teacher is not None else None
        window_add = windows.add
        kern = self.kernels
        nv = self.nv
        empty = np.empty
        track_tables = self.track_tables
        monitor = self.monitor
        mon_lo, mon_hi, mon_vlim = monitor.lo, monitor.hi, monitor.vlim
        if kern is not None:
            clamp_into, track_error, state_ok = kern.clamp_into, kern.track_error, kern.state_ok
            ctrl_view = dctrl[ai] if isinstance(ai, slice) else None  # a view into MjData.ctrl
        else:
            clamp_into = track_error = state_ok = ctrl_view = None
        ref_now: dict = {}
        alerts = self.alerts
        t0_wall = time.perf_counter()
        k = 0
        try:
            for k in range(steps):
                t = k * dt
                mj_step1(m, d)
                q = qpos[qi].copy()
                qd = qvel[vi].copy()
                computeAllTerms(pm, pd, q, qd)
                updateFramePlacements(pm, pd)
                logging = k % log_every == 0
                if clamp_into is not None and track_error is not None:  # the kernels' path
                    tau = empty(nv)
                    clamp_into(ctrl.step(t, q, qd), tau_max, tau, ctrl_view)
                    for _name, P_arr, p_view, acc in track_tables:
                        track_error(P_arr, k, p_view, acc)
                    if logging or guide_frames:
                        ref_now = {
                            name: P[k if k < kend else kend] for name, _f, P, kend, _a in ref_tables
                        }
                else:
                    tau = minimum(maximum(ctrl.step(t, q, qd), neg_tau_max), tau_max)
                    ref_now = {}
                    for name, fid, P, kend, add in ref_tables:
                        r = P[k if k < kend else kend]
                        ref_now[name] = r
                        p0, p1, p2 = oMf[fid].translation.tolist()
                        add(p0, p1, p2, r[0], r[1], r[2])
                if teacher_forces is not None:
                    points = None
                    if guide_frames:
                        points = {}
                        for name in guide_frames:
                            fid = fid_of[name]
                            ref = ref_now.get(name)
                            points[name] = (
                                oMf[fid].translation,
                                getFrameVelocity(pm, pd, fid, LWA).linear,
                                start_pos[name] if ref is None else ref,
                            )
                    forces = teacher_forces(t, points)
                    if forces or last_forces:
                        applier.write(d, forces)
                        if not _same(forces, last_forces):  # norms depend on the forces only
                            norms = applier.norms()
                            last_forces = forces
                    for name in force_frames:
                        window_add(t, name, norms.get(name, 0.0))
                if est is not None:
                    est.step(q, qd, tau, pd, logging or needs_contact)
                if ctrl_view is None:
                    dctrl[ai] = tau
                if logging:
                    p0, p1, p2 = oMf[p_fid].translation.tolist()
                    taught_t.append(t)
                    taught_p.append((p0, p1, p2))
                    taught_m.append(int(any(v > f_i for v in norms.values())))
                    clearance_update(d)
                    log_sample(t, q, qd, tau, ref_now, norms, est, samples % tf_every == 0)
                    samples += 1
                    r = ref_now.get(p_name)
                    if r is not None:
                        f_est = est.telemetry().get("f") if est is not None else None
                        alerts.sample(
                            t,
                            p_name,
                            math.dist((p0, p1, p2), tuple(r)),
                            0.0 if f_est is None else float(np.linalg.norm(f_est)),
                            max(norms.values(), default=0.0),
                        )
                if k % CHECK_EVERY == 0:
                    if state_ok is None or not (
                        state_ok(q, qd, mon_lo, mon_hi, mon_vlim)
                        and bad_qacc.number <= monitor.warnings_seen
                    ):
                        div = monitor_check(t, q, qd, bad_qacc.number)
                        if div is not None:
                            status, cause = "diverged", div.cause
                            break
                    if progress is not None and k % PROGRESS_EVERY == 0:
                        progress(t, s.duration)
                mj_step2(m, d)
            else:
                k = steps
        except KeyboardInterrupt:
            status, cause = "interrupted", f"interrupted by the user at t = {k * dt:.3f} s"
        except (ArithmeticError, np.linalg.LinAlgError) as e:
            # a numeric breakdown (an SVD that cannot converge on NaN) between two monitor
            # checks is the divergence the next check would report; with a finite state it is
            # a bug and propagates
            q_now, qd_now = qpos[qi], qvel[vi]
            if np.all(np.isfinite(q_now)) and np.all(np.isfinite(qd_now)):
                raise
            status = "diverged"
            cause = f"non-finite state at t = {k * dt:.3f} s (the controller stopped: {e})"
        wall = time.perf_counter() - t0_wall
        if kern is not None:  # the kernels' sums into the summary's TrackingErrors
            for name, _P, _p, acc in track_tables:
                self.errors[name].set_sums(*acc.tolist())
        summary = self._summary(status, k, wall)
        result = RunResult(
            status=status,
            summary=summary,
            steps=k,
            wall_s=wall,
            cause=cause,
            taught={
                "t": self.taught_t,
                "columns": tuple(primary.primitive.dims),
                "positions": self.taught_p,
                "interaction": self.taught_m,
                "frame": p_name,
            },
        )
        if self.log is not None:
            self.log.summary({k_: v for k_, v in summary.items() if k_ != "realtime_factor"})
            self.log.close(status)
        if status == "diverged":
            err = DivergenceError(f"simulation diverged: {cause}")
            err.result = result
            raise err
        if status == "interrupted":
            raise KeyboardInterrupt(cause)
        return result

    def _summary(self, status: str, steps: int, wall: float) -> dict:
        dt = self.cfg.dt
        sim_t = steps * dt
        return {
            "status": status,
            "duration_s": round(sim_t, 9),
            "steps": steps,
            "realtime_factor": round(sim_t / wall, 2) if wall > 0 else math.inf,
            "controller": self.cfg.controller,
            "robot": str(self.s.robot.name),
            "frames": {name: e.as_dict() for name, e in self.errors.items()},
            "interaction": self.windows.finish(),
            "obstacles": {n: c.as_dict() for n, c in self.clearance.result().items()},
            # a controller's own summary (TTC: definitions, transitions, time per definition;
            # tube: per-frame deviation, radius and share of time inside the tube)
            **(self.s.controller.summary() if hasattr(self.s.controller, "summary") else {}),
            **({"warnings": self.alerts.as_list()} if self.alerts.items else {}),
        }


def _same(a: list, b: list) -> bool:
    """Whether two force lists hold the same objects (the Teacher repeats unchanged forces)."""
    return len(a) == len(b) and all(map(operator.is_, a, b))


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

"""One logged sample of the closed loop: the topics a run writes at ``config.log_rate``.

``SampleLog.write`` sends, for the state the loop's current step controls: /joint_states,
/frames (every named frame's pose with its reference, when the controller has one), /tf (every
URDF link, every ``tf_every``-th sample), /wrench (applied and estimated), /interaction (the
teacher's frames), and the controller's telemetry: ``telemetry()["ttc_weights"]`` /
``["ttc_definition"]`` -> /ttc, ``telemetry()["tube"]`` = ``{frame: (dev_t [m], radius_t [m],
dev_r [rad] | None, radius_r [rad] | None)}`` -> /tube.

How /frames and /wrench reach the writer is chosen once, from the writer and the C kernels
(``kinteach.native``):

- ``views``: a writer with ``frames_views`` and the kernels: the writer reads the poses from
  Pinocchio's ``oMf`` itself and packs them with the references in C;
- ``flat``: a writer with ``frames_flat`` (``RunLogWriter``, ``BackgroundRunLogWriter``), no
  kernels: one flat list per topic in the order the message keeps (sorted frame names);
- ``dicts``: any other writer: ``frames`` and ``wrench`` with one dict per frame / force.

The same run gives the same bytes on the first two; a ``dicts`` writer formats the same values.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinteach.control.orientation import quat_wxyz
from kinteach.sim.forces import ForceApplier
from kinteach.sim.setup import RunSetup

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False

Quat = tuple[float, float, float, float]  # w, x, y, z


class SampleLog:
    """Writes the loop's logged samples to ``log`` (a run-log writer, open).

    Args:
        setup: the run (its Pinocchio data, whose ``oMf`` the loop keeps current, the frames,
            the controller and estimator whose telemetry is logged).
        log: the writer.
        applier: the run's teacher-force applier (the forces of its last write are logged).
        interaction_frames: the frames /interaction reports (the teacher's).
        tf_every: /tf on every ``tf_every``-th sample.
        kernels: ``kinteach.native.kernels()`` (None: the poses are read in Python).
    """

    def __init__(
        self,
        setup: RunSetup,
        log: Any,
        applier: ForceApplier,
        interaction_frames: tuple[str, ...],
        tf_every: int,
        kernels: Any | None,
    ) -> None:
        import pinocchio as pin

        self.log = log
        self.setup = setup
        self.applier = applier
        self.interaction_frames = interaction_frames
        self.tf_every = tf_every
        self.kernels = kernels
        self.f_i = setup.config.f_interaction
        self.names = tuple(setup.robot.joint_names)
        self.zero_nv = np.zeros(setup.pin_model.nv)
        self.samples = 0  # written so far
        pm, oMf = setup.pin_model, setup.pin_data.oMf
        links = [(pm.frames[i].name, i) for i in range(pm.nframes)
                 if pm.frames[i].type == pin.FrameType.BODY]  # fmt: skip
        self.link_names = tuple(n for n, _ in links)
        self.link_ids = tuple(i for _, i in links)
        self.frame_items = tuple(setup.frame_ids.items())  # (name, fid)
        # (translation, rotation) views into oMf (updated in place) for the kernels' poses
        self.frame_views = tuple((oMf[f].translation, oMf[f].rotation) for _, f in self.frame_items)
        self.link_views = tuple((oMf[f].translation, oMf[f].rotation) for f in self.link_ids)
        self.frame_poses = np.zeros((len(self.frame_views), 7))  # x y z qx qy qz qw rows
        self.link_poses = np.zeros((len(self.link_views), 7))
        # /frames' order (sorted names) over frame_items' rows
        self.frame_order = sorted(
            ((i, name) for i, (name, _f) in enumerate(self.frame_items)), key=lambda e: e[1]
        )
        self.sorted_views = tuple(self.frame_views[i] for i, _name in self.frame_order)
        self.views_pattern: tuple | None = None  # which references were None last sample
        self.views_layout: tuple = ()
        self.ref_quats: dict[str, tuple[list, Quat]] = {}  # frame -> (R_ref rows, quat)
        self.xyzquat = pin.SE3ToXYZQUAT  # (7,) x y z qx qy qz qw of an SE3
        flat = hasattr(log, "frames_flat")
        if flat and kernels is not None:
            self.write_frames = self._frames_views
        elif flat:
            self.write_frames = self._frames_flat
        else:
            self.write_frames = self._frames_dicts
        self.write_wrench = self._wrench_flat if flat else self._wrench_dicts
        self.write_tubes = self._tubes_rows if flat else self._tubes_each

    def write(
        self,
        t: float,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
        ref_now: dict[str, list[float]],
        norms: dict[str, float],
    ) -> None:
        """One sample at sim time ``t`` [s]: the state ``q, qd`` (Pinocchio order), the commanded
        torque ``tau`` (nv,) N m, the references ``ref_now`` (frame -> (3,) m) and the applied
        force norms ``norms`` (frame -> N)."""
        log = self.log
        est = self.setup.estimator
        log.joint_state(t, self.names, q, qd, tau)
        tel = self.setup.controller.telemetry() or {}
        self.write_frames(t, ref_now, tel.get("ref") or {})
        if self.samples % self.tf_every == 0:
            self.transforms(t)
        self.samples += 1
        etel = est.telemetry() if est is not None else {}
        self.write_wrench(t, etel.get("tau_ext", self.zero_nv), etel.get("f", _ZERO3),
                          etel.get("contact_link"))  # fmt: skip
        f_i = self.f_i
        for frame in self.interaction_frames:
            f = norms.get(frame, 0.0)
            log.interaction(t, frame, f > f_i, f)
        if "ttc_weights" in tel:
            log.ttc(t, str(tel.get("ttc_definition", "")), tel["ttc_weights"])
        tube = tel.get("tube")
        if tube:
            self.write_tubes(t, tube)

    # -- /frames -------------------------------------------------------------------------------
    def _frames_views(self, t: float, ref_now: dict, tel_ref: dict) -> None:
        """``views``: poses, references and quaternions packed by the kernels."""
        order = self.frame_order
        refs = tuple(ref_now.get(name) for _i, name in order)
        R_refs = tuple(tel_ref[name][1] if name in tel_ref else None for _i, name in order)
        pattern = tuple(r is None for r in refs) + tuple(R is None for R in R_refs)
        if pattern != self.views_pattern:
            self.views_pattern = pattern
            self.views_layout = tuple(
                (name, 3, 4, -1 if r is None else 3, -1 if R is None else 4)
                for (_i, name), r, R in zip(order, refs, R_refs, strict=True)
            )
        self.log.frames_views(t, self.views_layout, self.sorted_views, refs, R_refs)

    def _pose_rows(self) -> list[list[float]]:
        """Every named frame's x y z qx qy qz qw, in ``frame_items``' order."""
        if self.kernels is not None:  # in one call
            self.kernels.poses_xyzquat(self.frame_views, self.frame_poses)
            return self.frame_poses.tolist()
        oMf, xyzquat = self.setup.pin_data.oMf, self.xyzquat
        return [xyzquat(oMf[fid]).tolist() for _name, fid in self.frame_items]

    def _frames_flat(self, t: float, ref_now: dict, tel_ref: dict) -> None:
        """``flat``: one list in the sorted-name order /frames keeps (``frames_flat``)."""
        rows = self._pose_rows()
        vals: list[float] = []
        layout = []
        for i, name in self.frame_order:
            x, y, z, qx, qy, qz, qw = rows[i]
            vals += (x, y, z, qw, qx, qy, qz)
            r = ref_now.get(name)
            R_ref = tel_ref[name][1] if name in tel_ref else None
            if r is not None:
                vals += r
            if R_ref is not None:
                vals += self._ref_quat(name, R_ref)
            layout.append((name, 3, 4, -1 if r is None else len(r), -1 if R_ref is None else 4))
        self.log.frames_flat(t, tuple(layout), vals)

    def _frames_dicts(self, t: float, ref_now: dict, tel_ref: dict) -> None:
        """``dicts``: ``frames`` with one (pos, quat, ref_pos, ref_quat) per frame."""
        rows = self._pose_rows()
        frames = {}
        for (name, _fid), (x, y, z, qx, qy, qz, qw) in zip(self.frame_items, rows, strict=True):
            R_ref = tel_ref[name][1] if name in tel_ref else None
            ref_quat = None if R_ref is None else self._ref_quat(name, R_ref)
            frames[name] = ([x, y, z], [qw, qx, qy, qz], ref_now.get(name), ref_quat)
        self.log.frames(t, frames)

    def _ref_quat(self, name: str, R_ref: np.ndarray) -> Quat:
        """``quat_wxyz(R_ref)``, recomputed only when R_ref's values change (usually held)."""
        R = R_ref.tolist()
        hit = self.ref_quats.get(name)
        if hit is not None and hit[0] == R:
            return hit[1]
        quat = quat_wxyz(R_ref)
        self.ref_quats[name] = (R, quat)
        return quat

    # -- /tf, /wrench, /tube -----------------------------------------------------------------
    def transforms(self, t: float) -> None:
        """/tf: every URDF link's pose in the world."""
        if self.kernels is not None:
            poses = self.link_poses
            self.kernels.poses_xyzquat(self.link_views, poses)
        else:
            oMf, xyzquat = self.setup.pin_data.oMf, self.xyzquat
            poses = [xyzquat(oMf[fid]) for fid in self.link_ids]  # (n,) of (7,)
        self.log.transforms_xyzquat(t, "world", self.link_names, poses)

    def _wrench_flat(self, t: float, tau_e: np.ndarray, f_e: np.ndarray, link: Any) -> None:
        """``flat``: the applied forces and the estimates in one list (``wrench_flat``)."""
        vals: list[float] = []
        items = []
        for fr, p0, p1, p2, F0, F1, F2 in self.applier.written():
            vals += (F0, F1, F2, p0, p1, p2)
            items.append((fr, None, 3, 3))
        tl, fl = tau_e.tolist(), f_e.tolist()
        vals += tl
        vals += fl
        self.log.wrench_flat(t, tuple(items), vals, len(tl), len(fl), link)

    def _wrench_dicts(self, t: float, tau_e: np.ndarray, f_e: np.ndarray, link: Any) -> None:
        """``dicts``: ``wrench`` with one dict per applied force."""
        self.log.wrench(t, applied=self.applier.applied_dicts(), tau_ext_est=tau_e, f_est=f_e,
                        contact_link=link)  # fmt: skip

    def _tubes_rows(self, t: float, tube: dict) -> None:
        self.log.tubes(t, [(frame, *v) for frame, v in tube.items()])

    def _tubes_each(self, t: float, tube: dict) -> None:
        for frame, (dev_t, rad_t, dev_r, rad_r) in tube.items():
            self.log.tube(t, frame, dev_t, rad_t, dev_r, rad_r)

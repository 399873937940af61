"""Teacher forces into MuJoCo: a world force at a robot point as ``xfrc_applied``.

MuJoCo applies ``xfrc_applied[b] = [F; m]`` at body b's center of mass ``xipos[b]``. A force F
at another point p of the body is the same wrench as F at the CoM plus the moment of the offset,
``m = r x F`` with ``r = p - xipos[b]`` (docs/design.md §6). The point is computed from the MuJoCo
site at the link origin, ``p = site_xpos + site_xmat @ offset``, so after ``mj_step1`` point and
CoM belong to the same configuration (after a full ``mj_step`` both are one step behind qpos).

Per-step work is scalar Python or one C call: numpy's per-call overhead dominates a
3-vector cross product (§6). The loop calls ``write`` every step (a force object seen at the
previous step with read-only arrays, as the Teacher hands out, is not read again) and
``applied``/``norms`` only when it needs them.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True, slots=True)
class PointForce:
    """A force applied this step, as logged: the frame, the world point [m], the force [N]."""

    frame: str
    point: tuple[float, float, float]
    force: tuple[float, float, float]

    def as_dict(self) -> dict:
        """The /wrench ``applied`` entry."""
        return {"frame": self.frame, "point": list(self.point), "force": list(self.force)}


class _KernelWrite(NamedTuple):
    """What the kernel's last ``write`` was given and wrote (read back only when asked)."""

    forces: list  # the AppliedForce objects
    rows: tuple  # (body, site, o0, o1, o2, F0, F1, F2) per force, the kernel's input
    points: np.ndarray  # (n, 3) world points [m] the kernel wrote
    cleared: tuple  # bodies whose xfrc_applied rows the write zeroed first
    frozen: bool  # every array read-only: the same objects again hold the same values


class _MjArrays(NamedTuple):
    """An MjData and the arrays the kernel reads and writes (they never move)."""

    data: object
    xfrc_applied: np.ndarray
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    xipos: np.ndarray


class ForceApplier:
    """Writes world-frame point forces into ``data.xfrc_applied`` each step.

    Args:
        frame_body: semantic frame -> MuJoCo body id that carries it.
        frame_site: semantic frame -> MuJoCo site id at the frame's link origin.
    """

    write: Callable[[object, Sequence], None]
    """``write(data, forces)``: clear last step's forces, then add each ``AppliedForce(frame,
    point_offset, force)`` (the loop's per-step call: ``applied`` builds the log's view only
    when asked). The C kernel's form or the scalar Python one, bound at construction."""

    def __init__(self, frame_body: Mapping[str, int], frame_site: Mapping[str, int]) -> None:
        self.frame_body = dict(frame_body)
        self.frame_site = dict(frame_site)
        from kinteach import native

        k = native.kernels()
        self._kernel = None if k is None else k.apply_forces  # None: the scalar Python below
        self.write = self._write_python if self._kernel is None else self._write_kernel  # once
        self._points: dict[int, np.ndarray] = {}  # rows -> (rows, 3) buffer the kernel writes into
        self._offsets: dict[int, tuple] = {}  # id(read-only offset array) -> (it, its floats)
        self._pending: _KernelWrite | None = None  # the kernel's last write
        self._arrays: _MjArrays | None = None  # the MjData the kernel last wrote into
        self._touched: list[int] = []
        # (frame, p0, p1, p2, F0, F1, F2) of the last write; None: still in _pending
        self._rows: list[tuple] | None = []
        # the scalars of the forces of the last call, by object: a force handed in again (the
        # Teacher repeats an unchanged force; its arrays are read-only) is not read again
        self._cache: dict[int, tuple[object, tuple]] = {}

    def _scalars(self, f, cache: dict) -> tuple:
        """(body, site, offset (3 floats), force (3 floats)) of ``f``, remembered in ``cache``
        for the next call when its arrays are read-only (the entry keeps ``f`` alive, so its
        id stays unique)."""
        hit = self._cache.get(id(f))
        if hit is not None and hit[0] is f:
            row = hit[1]
        else:
            o0, o1, o2 = f.point_offset.tolist()
            F0, F1, F2 = f.force.tolist()
            row = (self.frame_body[f.frame], self.frame_site[f.frame], o0, o1, o2, F0, F1, F2)
            if f.point_offset.flags.writeable or f.force.flags.writeable:
                return row
        cache[id(f)] = (f, row)
        return row

    @property
    def uses_kernel(self) -> bool:
        """Whether ``write`` runs the C kernel ``apply_forces`` (bound at construction)."""
        return self._kernel is not None

    def _write_kernel(self, data, forces: Sequence) -> None:
        """``write`` by ``kinteach.native.apply_forces`` (the same formulas as
        ``_write_python``; held forces' scalars are not read again)."""
        kernel = self._kernel
        assert kernel is not None  # bound only when the kernels are built
        last = self._pending
        if last is not None and last.frozen and _same_objects(forces, last.forces):  # held
            rows, pts, clear = last.rows, last.points, last.cleared
        else:  # new force objects (a filtered or ramped force makes one every step)
            fbody, fsite, ocache = self.frame_body, self.frame_site, self._offsets
            rows_l = []
            frozen = True
            for f in forces:
                po, F = f.point_offset, f.force
                hit = ocache.get(id(po))  # the Teacher hands out one offset array per entry
                if hit is not None and hit[0] is po:
                    o = hit[1]
                else:
                    o = tuple(po.tolist())
                    if not po.flags.writeable:
                        ocache[id(po)] = (po, o)
                    else:
                        frozen = False
                if F.flags.writeable:
                    frozen = False
                fr = f.frame
                rows_l.append((fbody[fr], fsite[fr], *o, *F.tolist()))
            rows = tuple(rows_l)
            n = len(rows)
            pts = self._points.get(n)
            if pts is None:
                pts = self._points[n] = np.empty((n, 3))
            clear = tuple(self._touched)  # the kernel zeros the rows' own bodies too
            self._touched = [r[0] for r in rows]
        arrays = self._arrays
        if arrays is None or arrays.data is not data:  # MjData's arrays never move
            arrays = self._arrays = _MjArrays(data, data.xfrc_applied, data.site_xpos,
                                              data.site_xmat, data.xipos)  # fmt: skip
        kernel(arrays.xfrc_applied, arrays.site_xpos, arrays.site_xmat, arrays.xipos, clear,
               rows, pts)  # fmt: skip
        if last is None or rows is not last.rows:  # -> self._rows when asked
            self._pending = _KernelWrite(list(forces), rows, pts, clear, frozen)
        self._rows = None

    def written(self) -> list[tuple]:
        """(frame, p0, p1, p2, F0, F1, F2) of each force of the last ``write``."""
        if self._rows is None:
            assert self._pending is not None  # set by the write that cleared _rows
            forces, rows, P = (
                self._pending.forces,
                self._pending.rows,
                self._pending.points.tolist(),
            )
            self._rows = [
                (f.frame, *P[i], r[5], r[6], r[7])
                for i, (f, r) in enumerate(zip(forces, rows, strict=True))
            ]
        return self._rows

    def _write_python(self, data, forces: Sequence) -> None:
        """``write`` in scalar Python (the reference for the C kernel)."""
        xfrc = data.xfrc_applied  # (nbody, 6)
        for b in self._touched:
            xfrc[b] = 0.0
        self._touched = touched = []
        self._rows = rows = []
        if not forces:
            self._cache = {}
            return
        cache: dict[int, tuple[object, tuple]] = {}
        sx, sR, xi = data.site_xpos, data.site_xmat, data.xipos
        for f in forces:
            b, s, o0, o1, o2, F0, F1, F2 = self._scalars(f, cache)
            c = sx[s].tolist()
            if o0 == 0.0 and o1 == 0.0 and o2 == 0.0:  # at the link origin (the common case)
                p0, p1, p2 = c
            else:
                R = sR[s].tolist()  # (9,) row-major
                p0 = c[0] + R[0] * o0 + R[1] * o1 + R[2] * o2
                p1 = c[1] + R[3] * o0 + R[4] * o1 + R[5] * o2
                p2 = c[2] + R[6] * o0 + R[7] * o1 + R[8] * o2
            g = xi[b].tolist()
            r0, r1, r2 = p0 - g[0], p1 - g[1], p2 - g[2]
            row6 = xfrc[b]
            if b in touched:
                w = row6.tolist()
                row6[:] = (
                    w[0] + F0,
                    w[1] + F1,
                    w[2] + F2,
                    w[3] + (r1 * F2 - r2 * F1),
                    w[4] + (r2 * F0 - r0 * F2),
                    w[5] + (r0 * F1 - r1 * F0),
                )
            else:
                row6[:] = (F0, F1, F2, r1 * F2 - r2 * F1, r2 * F0 - r0 * F2, r0 * F1 - r1 * F0)
                touched.append(b)
            rows.append((f.frame, p0, p1, p2, F0, F1, F2))
        self._cache = cache

    def applied(self) -> list[PointForce]:
        """What the last ``write`` applied, with world points, for the log."""
        return [
            PointForce(fr, (p0, p1, p2), (F0, F1, F2))
            for fr, p0, p1, p2, F0, F1, F2 in self.written()
        ]

    def applied_dicts(self) -> list[dict]:
        """``[a.as_dict() for a in self.applied()]`` (the /wrench entries), built directly."""
        return [
            {"frame": fr, "point": [p0, p1, p2], "force": [F0, F1, F2]}
            for fr, p0, p1, p2, F0, F1, F2 in self.written()
        ]

    def norms(self) -> dict[str, float]:
        """Norm of the summed force per frame [N] of the last ``write`` (``force_norms``)."""
        pending = self._pending
        if self._rows is None and pending is not None and len(pending.rows) == 1:  # one force
            _b, _s, _o0, _o1, _o2, F0, F1, F2 = pending.rows[0]
            return {pending.forces[0].frame: math.sqrt(F0 * F0 + F1 * F1 + F2 * F2)}
        rows = self.written()
        if len(rows) == 1:
            fr, _p0, _p1, _p2, F0, F1, F2 = rows[0]
            return {fr: math.sqrt(F0 * F0 + F1 * F1 + F2 * F2)}
        return force_norms(self.applied())

    def apply(self, data, forces: Iterable) -> list[PointForce]:
        """Clear last step's forces, then add each ``AppliedForce(frame, point_offset, force)``.

        Returns what was applied, with world points, for the log.
        """
        self.write(data, list(forces))
        return self.applied()


def force_norms(applied: Sequence[PointForce]) -> dict[str, float]:
    """Norm of the summed applied force per frame [N]."""
    acc: dict[str, list[float]] = {}
    for a in applied:
        s = acc.setdefault(a.frame, [0.0, 0.0, 0.0])
        s[0] += a.force[0]
        s[1] += a.force[1]
        s[2] += a.force[2]
    return {k: math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) for k, v in acc.items()}


def _same_objects(a: Sequence, b: Sequence) -> bool:
    """Whether two force lists hold the same objects (the Teacher repeats unchanged forces;
    their arrays are read-only, so the same object has the same values)."""
    return len(a) == len(b) and all(map(operator.is_, a, b))

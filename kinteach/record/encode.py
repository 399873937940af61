"""The JSON bytes of each run-log topic's message (the run-log contract, ``kinteach.record``).

``TopicEncoder`` builds each message from string templates: the bytes ``jsontext.dumps`` gives
for the same payload (sorted keys, compact separators, ``float.__repr__``, ``null`` for None and
non-finite numbers; tests/record checks it), without building the payload's dicts. One
%-template per message structure (names, value counts, which references are present) is made
once and cached; a message holding a non-finite value takes the general path, which writes
``null`` in its place.
"""

# ruff: noqa: UP031 - %-templates keep the JSON braces readable (no {{ }} escaping)

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from kinteach.record.jsontext import (
    all_finite,
    float_slots,
    floats,
    json_array,
    json_number,
    json_opt_array,
    json_opt_string,
    json_string,
    template_literal,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

Pose = tuple[Any, Any, Any, Any]  # pos (3,) m, quat_wxyz (4,), ref_pos (3,) | None, ref_quat


def applied_fields(a: Any) -> tuple[Any, Any, Any, Any]:
    """(frame, point, force, label | None) of an applied force: a dict with those keys (label
    optional) or an object with ``frame``, ``point_offset``, ``force`` (and ``label``)."""
    if isinstance(a, Mapping):
        return a["frame"], a["point"], a["force"], a.get("label")
    return a.frame, a.point_offset, a.force, getattr(a, "label", None)


class TopicEncoder:
    """Formats messages; caches the JSON literals of names and the templates of structures."""

    def __init__(self) -> None:
        self._names: dict[str, str] = {}  # name -> its JSON string literal
        self._joint_names: tuple[tuple[str, ...], str] | None = None  # names, their JSON
        self._templates: dict[tuple, str] = {}  # message structure -> its %-template

    def name(self, name: str) -> str:
        """The JSON literal of a (frame, link, joint) name, cached."""
        lit = self._names.get(name)
        if lit is None:
            if not isinstance(name, str):
                raise TypeError(f"names are strings, got {name!r}")
            lit = self._names[name] = json_string(name)
        return lit

    def joint_state(
        self, names: Sequence[str], q: ArrayLike, qd: ArrayLike, tau: ArrayLike
    ) -> bytes:
        """``/joint_state``: names, q (nq,), qd (nv,), tau (nv,)."""
        cached = self._joint_names
        if cached is None or cached[0] is not names and cached[0] != tuple(names):
            cached = (tuple(names), "[" + ",".join(map(self.name, names)) + "]")
            self._joint_names = cached
        qv, qdv, tv = floats(q), floats(qd), floats(tau)
        vals = qv + qdv + tv
        if all_finite(vals):
            key = ("/joint_state", cached[1], len(qv), len(qdv), len(tv))
            tmpl = self._templates.get(key)
            if tmpl is None:
                tmpl = self._templates[key] = '{"names":%s,"q":[%s],"qd":[%s],"tau":[%s]}' % (
                    template_literal(cached[1]),
                    float_slots(len(qv)),
                    float_slots(len(qdv)),
                    float_slots(len(tv)),
                )
            return (tmpl % tuple(vals)).encode()
        return (
            '{"names":%s,"q":%s,"qd":%s,"tau":%s}'
            % (cached[1], json_array(qv), json_array(qdv), json_array(tv))
        ).encode()

    def frames(self, poses: Mapping[str, Pose]) -> bytes:
        """``/frames``: name -> pose (``Pose``), world frame, with ``error_m`` = |pos - ref_pos|."""
        key: list = ["/frames"]
        vals: list[float] = []
        for name in sorted(poses):
            pos, quat, ref_pos, ref_quat = poses[name]
            p, qu = floats(pos), floats(quat)
            if ref_pos is None:
                r = None
                vals += p
                vals += qu
            else:
                r = floats(ref_pos)
                vals.append(math.dist(p, r))
                vals += p
                vals += qu
                vals += r
            rq = None if ref_quat is None else floats(ref_quat)
            if rq is not None:
                vals += rq
            key.append(
                (name, len(p), len(qu), -1 if r is None else len(r), -1 if rq is None else len(rq))
            )
        if not all_finite(vals):
            return self._frames_general(poses)
        k = tuple(key)
        tmpl = self._templates.get(k)
        if tmpl is None:
            parts = []
            for name, n_p, n_q, n_r, n_rq in key[1:]:
                parts.append(
                    '%s:{"error_m":%s,"pos":[%s],"quat":[%s],"ref_pos":%s,"ref_quat":%s}'
                    % (
                        template_literal(self.name(name)),
                        "null" if n_r < 0 else "%r",
                        float_slots(n_p),
                        float_slots(n_q),
                        "null" if n_r < 0 else "[" + float_slots(n_r) + "]",
                        "null" if n_rq < 0 else "[" + float_slots(n_rq) + "]",
                    )
                )
            tmpl = self._templates[k] = '{"frames":{' + ",".join(parts) + "}}"
        return (tmpl % tuple(vals)).encode()

    def _frames_general(self, poses: Mapping[str, Pose]) -> bytes:
        """``/frames`` with non-finite values (written as null)."""
        parts = []
        for name in sorted(poses):
            pos, quat, ref_pos, ref_quat = poses[name]
            p = floats(pos)
            if ref_pos is None:
                rp = err = "null"
            else:
                r = floats(ref_pos)
                rp, err = json_array(r), json_number(math.dist(p, r))
            parts.append(
                '%s:{"error_m":%s,"pos":%s,"quat":%s,"ref_pos":%s,"ref_quat":%s}'
                % (
                    self.name(name),
                    err,
                    json_array(p),
                    json_array(floats(quat)),
                    rp,
                    json_opt_array(ref_quat),
                )  # fmt: skip
            )
        return ('{"frames":{' + ",".join(parts) + "}}").encode()

    def transforms(self, ns: int, parent: str, links: Mapping[str, tuple[Any, Any]]) -> bytes:
        """``/tf`` (foxglove.FrameTransforms) at ``ns``: link -> (pos (3,) m, quat_wxyz (4,))."""
        tail = ',"parent_frame_id":%s,"rotation":{"w":%%s,"x":%%s,"y":%%s,"z":%%s},' % (
            self.name(parent)
        )
        tail += '"timestamp":{"nsec":%d,"sec":%d},' % (ns % 1_000_000_000, ns // 1_000_000_000)
        tail += '"translation":{"x":%s,"y":%s,"z":%s}}'
        tmpl = '{"child_frame_id":%s' + tail
        parts = []
        for child, (pos, quat) in links.items():
            p = floats(pos)
            q = floats(quat)
            if len(p) != 3 or len(q) != 4:
                raise ValueError(f"/tf {child!r}: pos (3,) and quat (4,) expected")
            w, x, y, z = map(json_number, q)
            parts.append(tmpl % (self.name(child), w, x, y, z, *map(json_number, p)))
        return ('{"transforms":[' + ",".join(parts) + "]}").encode()

    def transforms_xyzquat(
        self, ns: int, parent: str, links: Sequence[str], rows: list[list[float]]
    ) -> bytes:
        """``transforms`` from finite rows ``x, y, z, qx, qy, qz, qw`` (one per link)."""
        tmpl = (
            '{"child_frame_id":%%s,"parent_frame_id":%s,"rotation":{"w":%%r,"x":%%r,"y":%%r,'
            '"z":%%r},"timestamp":{"nsec":%d,"sec":%d},"translation":{"x":%%r,"y":%%r,"z":%%r}}'
        ) % (self.name(parent), ns % 1_000_000_000, ns // 1_000_000_000)
        names = self.name
        parts = [
            tmpl % (names(n), qw, qx, qy, qz, x, y, z)
            for n, (x, y, z, qx, qy, qz, qw) in zip(links, rows, strict=True)
        ]
        return ('{"transforms":[' + ",".join(parts) + "]}").encode()

    def wrench(
        self,
        applied: Sequence[Any],
        tau_ext_est: ArrayLike | None,
        f_est: ArrayLike | None,
        contact_link: str | None,
    ) -> bytes:
        """``/wrench``: applied forces (dicts with frame, point, force, optional label, or
        objects with ``frame``, ``point_offset``, ``force``), their total and norm, and the
        estimates (each may be None)."""
        items, t0, t1, t2 = [], 0.0, 0.0, 0.0
        for a in applied:
            frame, point, force, label = applied_fields(a)
            f = floats(force)
            lab = ',"label":%s' % json_string(label) if label else ""
            items.append(
                '{"force":%s,"frame":%s%s,"point":%s}'
                % (json_array(f), self.name(frame), lab, json_array(floats(point)))
            )
            t0, t1, t2 = t0 + f[0], t1 + f[1], t2 + f[2]
        fe = None if f_est is None else floats(f_est)
        body = (
            '{"applied":[%s],"applied_norm":%s,"applied_total":%s,"contact_link":%s,'
            '"f_est":%s,"f_est_norm":%s,"tau_ext_est":%s}'
        ) % (
            ",".join(items),
            json_number(math.hypot(t0, t1, t2)),
            json_array([t0, t1, t2]),
            json_opt_string(contact_link),
            "null" if fe is None else json_array(fe),
            "null" if fe is None else json_number(math.hypot(*fe)),
            json_opt_array(tau_ext_est),
        )
        return body.encode()

    def interaction(self, frame: str, active: bool, force_norm: float) -> bytes:
        """``/interaction``: the mask and |f| N of a frame."""
        return (
            '{"active":%s,"force_norm":%s,"frame":%s}'
            % ("true" if active else "false", json_number(float(force_norm)), self.name(frame))
        ).encode()

    def tube(
        self,
        frame: str,
        deviation_t: float,
        radius_t: float,
        deviation_r: float | None,
        radius_r: float | None,
    ) -> bytes:
        """``/tube``: translation deviation and radius (m), rotation ones (rad) or None."""
        return (
            '{"deviation_r":%s,"deviation_t":%s,"frame":%s,"radius_r":%s,"radius_t":%s}'
            % (
                "null" if deviation_r is None else json_number(float(deviation_r)),
                json_number(float(deviation_t)),
                self.name(frame),
                "null" if radius_r is None else json_number(float(radius_r)),
                json_number(float(radius_t)),
            )
        ).encode()

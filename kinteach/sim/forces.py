"""Teacher forces into MuJoCo: a world force at a robot point as ``xfrc_applied``.

MuJoCo applies ``xfrc_applied[b] = [F; m]`` at body b's center of mass ``xipos[b]``. A force F
at another point p of the body is the same wrench as F at the CoM plus the moment of the offset,
``m = r x F`` with ``r = p - xipos[b]`` (DESIGN.md §6). The point is computed from the MuJoCo
site at the link origin, ``p = site_xpos + site_xmat @ offset``, so after ``mj_step1`` point and
CoM belong to the same configuration (after a full ``mj_step`` both are one step behind qpos).

Per-step work is scalar Python: a 3-vector cross product with numpy costs ~20 us (§6).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class PointForce:
    """A force applied this step, as logged: the frame, the world point [m], the force [N]."""

    frame: str
    point: tuple[float, float, float]
    force: tuple[float, float, float]

    def as_dict(self) -> dict:
        """The /wrench ``applied`` entry."""
        return {"frame": self.frame, "point": list(self.point), "force": list(self.force)}


class ForceApplier:
    """Writes world-frame point forces into ``data.xfrc_applied`` each step.

    Args:
        frame_body: semantic frame -> MuJoCo body id that carries it.
        frame_site: semantic frame -> MuJoCo site id at the frame's link origin.
    """

    def __init__(self, frame_body: Mapping[str, int], frame_site: Mapping[str, int]) -> None:
        self.frame_body = dict(frame_body)
        self.frame_site = dict(frame_site)
        self._touched: set[int] = set()

    def apply(self, data, forces: Iterable) -> list[PointForce]:  # noqa: ANN001 - MjData
        """Clear last step's forces, then add each ``AppliedForce(frame, point_offset, force)``.

        Returns what was applied, with world points, for the log.
        """
        xfrc = data.xfrc_applied  # (nbody, 6)
        for b in self._touched:
            xfrc[b, :] = 0.0
        self._touched.clear()
        out: list[PointForce] = []
        sx, sR, xi = data.site_xpos, data.site_xmat, data.xipos
        for f in forces:
            b = self.frame_body[f.frame]
            s = self.frame_site[f.frame]
            o0, o1, o2 = f.point_offset.tolist()
            F0, F1, F2 = f.force.tolist()
            R = sR[s].tolist()  # (9,) row-major
            c = sx[s].tolist()
            p0 = c[0] + R[0] * o0 + R[1] * o1 + R[2] * o2
            p1 = c[1] + R[3] * o0 + R[4] * o1 + R[5] * o2
            p2 = c[2] + R[6] * o0 + R[7] * o1 + R[8] * o2
            g = xi[b].tolist()
            r0, r1, r2 = p0 - g[0], p1 - g[1], p2 - g[2]
            row = xfrc[b]
            row[0] += F0
            row[1] += F1
            row[2] += F2
            row[3] += r1 * F2 - r2 * F1
            row[4] += r2 * F0 - r0 * F2
            row[5] += r0 * F1 - r1 * F0
            self._touched.add(b)
            out.append(PointForce(f.frame, (p0, p1, p2), (F0, F1, F2)))
        return out


def force_norms(applied: Sequence[PointForce]) -> dict[str, float]:
    """Norm of the summed applied force per frame [N]."""
    acc: dict[str, list[float]] = {}
    for a in applied:
        s = acc.setdefault(a.frame, [0.0, 0.0, 0.0])
        s[0] += a.force[0]
        s[1] += a.force[1]
        s[2] += a.force[2]
    return {k: math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) for k, v in acc.items()}

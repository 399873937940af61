"""External force estimation for the closed loop: observer + contact link + contact force.

``ForceEstimator.step(q, qd, tau_applied, data)`` runs the momentum observer
(:mod:`kinteach.estimation.observer`), finds the contact link on the chains toward the robot's
named frames (:mod:`kinteach.estimation.contact`) and returns ``ForceEstimate(tau_e, link,
point, f_e, chain)``. On a tree (Justin) every chain is tried and the one whose detected joint
lies deepest wins (a push on the left arm makes the right arm's chain stop at a torso joint).

Thresholds: ``DEFAULT_THRESHOLD`` = 0.1 Nm per joint. The simulated observer has no sensor
noise and Pinocchio's model equals MuJoCo's: at rest it reads ~1e-14 Nm, and a 20 N push on
the moving lwr4 is tracked within 0.4 % (its 10 ms lag; tests/estimation), so 0.1 Nm sits far
above the error and below the smallest torque of interest: 5 N (the TTC insertion threshold
f_i) on the 0.078 m flange lever gives 0.39 Nm. With sensor noise use ``noise_thresholds`` on
a contact-free window. Too high a threshold picks a link too close to the base (docs/design.md 6).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from kinteach import native
from kinteach.estimation.contact import (
    DEFAULT_THRESHOLD,
    FORCE_DAMPING,
    ContactChain,
    as_thresholds,
    build_chain,
    contact_index,
    contact_resolver,
    resolve_contact,
)
from kinteach.estimation.observer import DEFAULT_GAIN, MomentumObserver

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


class ForceEstimate(NamedTuple):
    """One step's estimate: ``tau_e`` (nv,) [Nm]; the contact ``link`` (None: no contact); the
    assumed contact ``point`` (3,) [m, world] or None; ``f_e`` (3,) [N, world] (zero without
    contact); ``chain`` the tip frame whose chain found the contact (None without contact)."""

    tau_e: np.ndarray
    link: str | None
    point: np.ndarray | None
    f_e: np.ndarray
    chain: str | None


class ForceEstimator:
    """Momentum observer + contact-link detection + ``tau_e = J_C^T f_e``.

    ``tips``: frame ids or names whose chains may be touched (e.g. the robot's ``ee`` frame;
    on a tree, one tip per branch). ``gain`` K_O [1/s], ``thresholds`` scalar or (nv,) [Nm],
    ``damping`` viscous joint damping (nv,) [Nm s/rad] of the simulator (None: 0),
    ``force_damping`` the DLS lambda [m] of the force solve.
    """

    __slots__ = ("_chains", "_damp", "_hint", "_model", "_rdata", "_resolver", "_thr", "observer")

    def __init__(
        self,
        model,
        dt: float,
        tips: Sequence[int | str],
        *,
        gain: float = DEFAULT_GAIN,
        thresholds: float | Sequence[float] | np.ndarray = DEFAULT_THRESHOLD,
        damping: np.ndarray | None = None,
        force_damping: float = FORCE_DAMPING,
    ) -> None:
        ids = [model.getFrameId(t) if isinstance(t, str) else int(t) for t in tips]
        for t, fid in zip(tips, ids, strict=True):
            if not 0 <= fid < model.nframes:
                names = [f.name for f in model.frames]
                raise ValueError(f"unknown frame {t!r}; available frames: {names}")
        if not ids:
            raise ValueError("ForceEstimator needs at least one tip frame")
        self._model = model
        self._chains: tuple[ContactChain, ...] = tuple(build_chain(model, f) for f in ids)
        self._thr = as_thresholds(thresholds, model.nv)
        self._damp = float(force_damping)
        self.observer = MomentumObserver(model, dt, gain, damping=damping)
        self._hint: tuple[int, int] | None = None  # (chain, index) resolved at the last step
        self._rdata = None  # the pinocchio Data the resolver was built for
        self._resolver = None  # its kinteach.native ContactResolver (None: the Python path)

    @property
    def chains(self) -> tuple[ContactChain, ...]:
        """The chains searched, one per tip frame."""
        return self._chains

    def reset(self) -> None:
        """Restart the observer (``r = 0``) at the next step."""
        self.observer.reset()
        self._hint = None

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data) -> ForceEstimate:
        """Observer update with the applied torque ``tau`` (nv,) [Nm]; ``data`` fresh at (q, qd)
        (``M``, ``nle``, ``J``, ``oMi``: the loop contract of ``kinteach.control.interface``).

        With the C kernels the contact resolution after the observer is one call of a
        ``ContactResolver`` built for ``data`` on first use (``contact.contact_resolver``: it
        reads ``data``'s Jacobian and placements in place, so it is rebuilt when another Data
        comes): the same (link, point, f_e, chain) as the Python path below to rounding, and the
        same hint. On the lwr4 the whole step takes 2.3-2.8 us (observer 1.3 us) with it, 7.7-23
        us without (the distal-link searches cost the most)."""
        tau_e = self.observer.step(q, qd, tau, data)
        if native.kernels() is not None:
            if data is not self._rdata:
                self._rdata = data
                self._resolver = contact_resolver(self._model, data, self._chains, self._thr,
                                                  self._damp)  # fmt: skip
            if self._resolver is not None:
                return self._resolved(tau_e)
        best, best_i = -1, -1
        for n, chain in enumerate(self._chains):
            i = contact_index(tau_e, self._thr, chain)
            if i is not None and i > best_i:
                best, best_i = n, i
        if best < 0:
            self._hint = None
            return ForceEstimate(tau_e, None, None, _ZERO3, None)
        chain = self._chains[best]
        hint = self._hint[1] if self._hint is not None and self._hint[0] == best else None
        i, p, f = resolve_contact(self._model, data, chain, best_i, tau_e, self._damp, hint)
        self._hint = (best, i)
        return ForceEstimate(tau_e, chain.links[i], p, f, chain.tip)

    def _resolved(self, tau_e: np.ndarray) -> ForceEstimate:
        """``step``'s contact resolution by the native resolver (fresh p, f: estimates are kept)."""
        p, f = np.empty(3), np.empty(3)  # (3,) [m], (3,) [N] world
        hc, hi = (-1, -1) if self._hint is None else self._hint
        resolver = self._resolver
        assert resolver is not None  # step calls this only once the resolver is built
        found = resolver.resolve(tau_e, hc, hi, p, f)  # (chain, index) or None
        self._hint = found
        if found is None:
            return ForceEstimate(tau_e, None, None, _ZERO3, None)
        chain = self._chains[found[0]]
        return ForceEstimate(tau_e, chain.links[found[1]], p, f, chain.tip)

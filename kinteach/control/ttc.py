"""Task Transition Control: barycentric blending of task definitions ([Saveriano2015] IV-A).

The commanded joint velocity is ``qdot = sum_j w_j qdot^j`` (eq. 1), ``qdot^j`` the prioritized
IK solution of definition j. The weights follow (eq. 2)::

    w^(s+1) = -sum_{j=1..s} k_j w^(j) + k_0 (w_d - w),     w_d in {e_1, ..., e_l}   (eq. 3)

from ``w`` in the simplex with zero derivatives (eqs. 4-5).

Gains: every pole at ``-omega``, i.e. the characteristic polynomial ``(p + omega)^(s+1)``,
``k_j = binom(s+1, j) omega^(s+1-j)``. Its unit step response ``h(t) = P(s+1, omega t)`` (the
regularized lower incomplete gamma function) rises monotonically from 0 to 1: an all-real-pole
system without zeros has a nonnegative impulse response. ``omega`` is set from the settling
time: ``h(T_settle) = 1 - SETTLE_FRACTION`` (2 %), so ``omega = gammainccinv(s+1, 0.02) / T``;
for s = 1 (critically damped, C^1 weights) and T = 0.3 s, ``omega = 5.834 / 0.3 = 19.4 rad/s``.

Why ``w`` stays in the simplex (Theorem 1), with the exact discretization used here:

- *Sum.* All components share the same linear dynamics, so ``sigma = 1^T w`` obeys them too
  with input ``1^T w_d = 1``; started at ``sigma = 1`` with zero derivatives (the equilibrium
  for input 1) it stays at 1. The discrete input matrix is built as ``B_d = (I - A_d) e_0``,
  which makes that equilibrium a fixed point of the discrete map to rounding.
- *Nonnegativity.* Component j sees a 0/1 input that switches at step boundaries. By
  superposition ``w_j(t) = w_j(0) + sum_m (+-1) h(t - t_m)`` with alternating signs and
  ``t_1 < t_2 < ...``; starting from 0 the first sign is +, starting from 1 the first is -.
  Grouping consecutive terms in pairs ``h(t - t_m) - h(t - t_{m+1}) >= 0`` (h nondecreasing)
  gives ``0 <= w_j <= 1``. The zero-order-hold discretization is exact for such inputs, so the
  sampled weights obey the same bounds.
- *Bound.* With ``w`` in the simplex, ``||qdot|| <= sum_j w_j ||qdot^j|| <= max_j ||qdot^j||``.

:attr:`TaskTransitionController.weights` clips rounding-level negatives (~1e-17) and
renormalizes, so the returned weights are in the simplex to machine precision.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from math import comb, factorial
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.special import gammainccinv

from kinteach.errors import InputError

SETTLE_FRACTION = 0.02
"""A weight has settled when it is within 2 % of its target (the usual settling-time band)."""


def transition_gains(order_s: int, settling_time: float) -> np.ndarray:
    """Gains ``k_0..k_s`` of eq. 2 with all poles at ``-omega`` and the given 2 % settling time.

    Returns:
        (s+1,) array ``[k_0, ..., k_s]`` (``k_j`` in 1/s^(s+1-j)).
    """
    n = order_s + 1
    omega = float(gammainccinv(n, SETTLE_FRACTION)) / settling_time  # rad/s
    return np.array([comb(n, j) * omega ** (n - j) for j in range(n)])


class TaskTransitionController:
    """Barycentric weights of l task definitions, stepped at a fixed rate ([Saveriano2015] eq. 2).

    Args:
        definitions: the l task stacks (names, highest priority first); index j of
            :meth:`step` refers to ``definitions[j]``.
        order_s: ``s`` of eq. 2 (weights are C^s in time); 0 gives first-order lag.
        settling_time: 2 % settling time of one transition, s.
        dt: control period, s.
        initial_index: the definition active at start (``w = e_initial``).

    The step is bound once, at construction: the C kernel ``ttc_weights`` when built, else the
    numpy step (the reference, ``kinteach.native.numpy_only()``).
    """

    step: Callable[[int], np.ndarray]
    """``step(target_index)``: advance one period ``dt`` with ``w_d = e_target`` held over the
    step; returns ``w`` (l,)."""
    step_active: Callable[[int, float], tuple[np.ndarray, Sequence[int]]]
    """``step_active(target_index, threshold)``: ``(step(target_index), active(threshold))`` in
    one call (the loop's; with the C kernel one kernel call, the indices then a tuple)."""

    def __init__(
        self,
        definitions: Sequence[tuple[str, ...]],
        order_s: int = 1,
        settling_time: float = 0.3,
        dt: float = 0.001,
        *,
        initial_index: int = 0,
    ) -> None:
        l = len(definitions)
        if l < 1:
            raise InputError("TTC needs at least one task definition, got 0")
        if not (isinstance(order_s, int) and 0 <= order_s <= 6):
            raise InputError(f"TTC order_s = {order_s!r}: must be an integer in [0, 6]")
        if not (np.isfinite(settling_time) and settling_time > 0.0):
            raise InputError(f"TTC settling_time = {settling_time!r} s: must be > 0")
        if not (np.isfinite(dt) and dt > 0.0):
            raise InputError(f"TTC dt = {dt!r} s: must be > 0")
        if not 0 <= initial_index < l:
            raise InputError(f"TTC initial_index = {initial_index}: must be in [0, {l - 1}]")
        self._definitions = tuple(tuple(d) for d in definitions)
        self.order_s = order_s
        self.settling_time = float(settling_time)
        self.dt = float(dt)
        self.gains = transition_gains(order_s, settling_time)  # (s+1,) k_0..k_s
        n = order_s + 1
        # Companion form of eq. 2 for one component, state x = [w, w', ..., w^(s)].
        A = np.zeros((n, n))  # (n, n)
        A[:-1, 1:] = np.eye(n - 1)
        A[-1, :] = -self.gains
        self.A_d = expm(A * dt)  # (n, n) exact zero-order-hold transition
        self.B_d = (np.eye(n) - self.A_d)[:, 0].copy()  # (n,) = int_0^dt e^{A t} dt B
        # B_d e_target^T (n, l) per target: X += it adds B_d to the target's column (+ 0 to
        # the others, exact), one in-place add instead of a column update
        self._B_cols = []
        for j in range(l):
            Bj = np.zeros((n, l))
            Bj[:, j] = self.B_d
            Bj.flags.writeable = False
            self._B_cols.append(Bj)
        self._X = np.zeros((n, l))  # (n, l) state of every weight
        from kinteach import native

        k = native.kernels()  # the form of eq. 2's step, chosen once (docs/design.md 2)
        self._kernel = None if k is None else k.ttc_weights
        if self._kernel is None:
            self.step, self.step_active = self._step_numpy, self._step_active_numpy
        else:
            self.step, self.step_active = self._step_kernel, self._step_active_kernel
        self._X[0, initial_index] = 1.0
        self._target = initial_index
        self._update_weights()

    @property
    def definitions(self) -> tuple[tuple[str, ...], ...]:
        """The task definitions, in index order."""
        return self._definitions

    @property
    def target(self) -> int:
        """Index of the definition the weights are moving to (``w_d``)."""
        return self._target

    @property
    def weights(self) -> np.ndarray:
        """Current barycentric weights ``w`` (l,), read-only: nonnegative, summing to 1."""
        return self._w

    def _update_weights(self) -> None:
        x = self._X[0].tolist()  # (l,) l <= a few: Python floats beat numpy's call overhead
        self._x0 = x
        x = [v if v > 0.0 else 0.0 for v in x]  # clip rounding-level negatives
        total = sum(x)
        w = np.array([v / total for v in x])  # (l,)
        w.flags.writeable = False
        self._w = w

    @property
    def weight_rates(self) -> np.ndarray:
        """Current ``dw/dt`` (l,), 1/s (for s = 0 it is ``k_0 (w_d - w)``)."""
        if self.order_s == 0:
            w_d = np.zeros(self._X.shape[1])
            w_d[self._target] = 1.0
            return self.gains[0] * (w_d - self._X[0])
        return self._X[1].copy()

    def active(self, threshold: float = 0.0) -> list[int]:
        """Indices of definitions whose weight exceeds ``threshold`` (only these need qdot^j).

        With ``threshold = 0`` this is exact; a left definition's weight decays exponentially
        and stays nonzero for tens of seconds, so a loop may pass e.g. 1e-6: dropping those rows
        changes qdot by at most ``threshold * sum ||qdot^j||`` and keeps Theorem 1's bound.
        """
        x0 = self._x0
        if x0 is None:  # stepped by the kernel, which leaves X[0] in place
            x0 = self._x0 = self._X[0].tolist()
        return [j for j, wj in enumerate(x0) if wj > threshold]

    @property
    def uses_kernel(self) -> bool:
        """Whether the C kernel steps eq. 2 (bound at construction)."""
        return self._kernel is not None

    def _check_target(self, target_index: int) -> None:
        if not 0 <= target_index < len(self._B_cols):
            raise IndexError(
                f"target_index {target_index} out of range for {self._X.shape[1]} definitions"
            )

    def _step_active_numpy(
        self, target_index: int, threshold: float
    ) -> tuple[np.ndarray, Sequence[int]]:
        return self._step_numpy(target_index), self.active(threshold)

    def _step_active_kernel(
        self, target_index: int, threshold: float
    ) -> tuple[np.ndarray, Sequence[int]]:
        return self._kernel_step(target_index, threshold)

    def _step_kernel(self, target_index: int) -> np.ndarray:
        return self._kernel_step(target_index, None)[0]

    def _kernel_step(self, target_index: int, threshold: float | None) -> tuple[np.ndarray, Any]:
        """``step`` by ``kinteach.native.ttc_weights`` (X in place; ``active`` then reads X[0]
        when asked): ``(w, the active tuple or None without a threshold)``."""
        self._check_target(target_index)
        kernel = self._kernel
        assert kernel is not None  # bound only when the kernels are built
        self._target = target_index
        w = np.empty(self._X.shape[1])  # (l,) a new array: callers may keep the last one
        args = (self.A_d, self._X, self.B_d, target_index, self._X, w)
        active = kernel(*args) if threshold is None else kernel(*args, threshold)
        self._x0 = None
        w.flags.writeable = False
        self._w = w
        return w, active

    def _step_numpy(self, target_index: int) -> np.ndarray:
        """The step in numpy (the reference for the kernel): ``X <- A_d X + B_d e_target^T``."""
        self._check_target(target_index)
        self._target = target_index
        X = self.A_d @ self._X  # (n, l)
        X += self._B_cols[target_index]  # column target_index += B_d
        self._X = X
        self._update_weights()
        return self._w

    def blend(self, qdots: np.ndarray) -> np.ndarray:
        """``qdot = sum_j w_j qdot^j`` ([Saveriano2015] eq. 1) of (l, nv) rows; returns (nv,)."""
        return self._w @ qdots

    def max_weight_rate(self) -> float:
        """Bound on ``sum_j |dw_j/dt|`` over any switching sequence, 1/s.

        Each component's rate is an alternating sum ``sum_m (+-1) h'(t - t_m)`` of the impulse
        response ``h'(t) = omega^n t^(n-1) e^(-omega t) / (n-1)!`` (n = s+1, an Erlang density).
        For s = 0 ``h'`` is monotone and the alternating sum is at most ``max h' = omega``; for
        s >= 1 it is unimodal (rising, then falling), so at most ``2 max h'``, with
        ``max h' = omega (n-1)^(n-1) e^-(n-1) / (n-1)!`` at ``t = (n-1)/omega``. Summed over
        the l components. So the blended velocity changes per step by at most
        ``max_weight_rate() * dt * max_j ||qdot^j||`` while the ``qdot^j`` are held.
        """
        l = self._X.shape[1]
        n = self.order_s + 1
        omega = float(self.gains[0]) ** (1.0 / n)
        peak = omega * (n - 1) ** (n - 1) * np.exp(-(n - 1)) / factorial(n - 1)
        return (1 if n == 1 else 2) * l * float(peak)

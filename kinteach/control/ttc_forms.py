"""The two forms of TTC's per-step law outside ``TTCCore``: C kernels or numpy, chosen once.

``TTCController`` runs its Python step where ``TTCCore`` does not apply (``feedback =
commanded``, a Data with mimic-extended Jacobians, no kernels). That step's hot pieces exist
twice, the numpy form being the reference: the stacks' prioritized IK (:class:`NumpyStacks`,
:class:`KernelStacks`) and three small products (:class:`SmallLaws`). :func:`stacks_for` and
:func:`small_laws_for` pick one form from ``kinteach.native.kernels()`` (None inside
``kinteach.native.numpy_only()``) when the controller is reset; the step never branches on it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Protocol

import numpy as np

from kinteach.control.prioritized import (
    DEFAULT_DAMPING,
    DEFAULT_RANK_TOL,
    CholeskyMemo,
    TaskTerm,
    prioritized_step,
)
from kinteach.control.tasks import definition_velocities
from kinteach.control.ttc_law import push_row

Terms = Mapping[str, TaskTerm]
"""The step's task terms by name (``T_ee``, ``T_ee.p``, ``T_ee.R``, ``T_ic``, ``T_ns``)."""


class Stacks(Protocol):
    """``qdot^j`` of TTC's definitions by prioritized IK (either form)."""

    def one(self, names: tuple[str, ...], terms: Terms) -> np.ndarray:
        """``qdot`` (nv,) [rad/s] of one stack of task names, highest priority first."""
        ...

    def many(self, active: Sequence[int], terms: Terms) -> np.ndarray:
        """``qdot^j`` (l, nv) of the active definitions (zero rows for the others)."""
        ...


class NumpyStacks:
    """The stacks by :func:`~kinteach.control.prioritized.prioritized_step` (the reference;
    ``many`` is :func:`~kinteach.control.tasks.definition_velocities`: a prefix shared by
    several active definitions is solved once); levels where the Cholesky path declined are
    remembered (``CholeskyMemo``, cost only)."""

    def __init__(self, nv: int, stacks: tuple[tuple[str, ...], ...]) -> None:
        self.nv, self.stacks = nv, stacks
        self._memo = CholeskyMemo()
        self._zero = np.zeros(nv)

    def one(self, names: tuple[str, ...], terms: Terms) -> np.ndarray:
        last, memo, nv = len(names) - 1, self._memo, self.nv
        qdot, N = prioritized_step(
            terms[names[0]], None, None, nv, project=last > 0, memo=memo, key=names[:1]
        )
        for k in range(1, last + 1):
            qdot, N = prioritized_step(
                terms[names[k]], qdot, N, nv, project=k < last, memo=memo, key=names[: k + 1]
            )
        return self._zero if qdot is None else qdot

    def many(self, active: Sequence[int], terms: Terms) -> np.ndarray:
        return definition_velocities(self.stacks, terms, self.nv, active=active, memo=self._memo)


class KernelStacks:
    """The stacks by ``kinteach.native.prioritized_solve`` (the same recursion, one C call per
    stack; sharing a prefix would save less than a call)."""

    def __init__(self, solve: Callable, nv: int, stacks: tuple[tuple[str, ...], ...]) -> None:
        self._solve, self.nv, self.stacks = solve, nv, stacks

    def one(self, names: tuple[str, ...], terms: Terms) -> np.ndarray:
        qdot = np.empty(self.nv)  # (nv,)
        self._solve(tuple(terms[n] for n in names), DEFAULT_DAMPING, DEFAULT_RANK_TOL, qdot)
        return qdot

    def many(self, active: Sequence[int], terms: Terms) -> np.ndarray:
        qdots = np.zeros((len(self.stacks), self.nv))  # (l, nv)
        for j in active:
            self._solve(tuple(terms[n] for n in self.stacks[j]), DEFAULT_DAMPING,
                        DEFAULT_RANK_TOL, qdots[j])  # fmt: skip
        return qdots


def stacks_for(kernels: ModuleType | None, nv: int, stacks: tuple[tuple[str, ...], ...]) -> Stacks:
    """The C form when the kernels are built (``kernels`` not None), else the numpy form."""
    if kernels is None:
        return NumpyStacks(nv, stacks)
    return KernelStacks(kernels.prioritized_solve, nv, stacks)


@dataclass(frozen=True, slots=True)
class SmallLaws:
    """Three products of the Python step, in one form.

    Attributes:
        rotation_error: ``(R0, R) -> vee(log(R0 R^T))`` (3 floats, rad), ``R0``, ``R`` (3, 3).
        push_row: ``(J, r, n) -> n^T J_C`` (1, nv) (:func:`~kinteach.control.ttc_law.push_row`).
        add_inertia: ``(tau, a, M, qdot, qdot_prev) -> tau + a M (qdot - qdot_prev)`` (nv,),
            ``M`` read from its upper triangle; the C form adds into ``tau`` in place.
    """

    rotation_error: Callable[[np.ndarray, np.ndarray], list[float]]
    push_row: Callable[[np.ndarray, Sequence[float], Sequence[float]], np.ndarray]
    add_inertia: Callable[[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def small_laws_for(kernels: ModuleType | None) -> SmallLaws:
    """``SmallLaws`` by the C kernels (``log3_of_product``, ``push_row``, ``symv_add``) when
    built, else in numpy (Pinocchio's ``log3``, BLAS ``symv``)."""
    if kernels is None:
        import pinocchio as pin
        from scipy.linalg import get_blas_funcs

        (symv,) = get_blas_funcs(("symv",), dtype=np.float64)  # from A's upper triangle

        def rotation_error(R0: np.ndarray, R: np.ndarray) -> list[float]:
            return pin.log3(R0 @ R.T).tolist()

        def add_inertia(tau, a, M, qdot, qdot_prev) -> np.ndarray:
            return tau + symv(a, M, qdot - qdot_prev, lower=0)

        return SmallLaws(rotation_error, push_row, add_inertia)
    k = kernels
    w_rot = np.empty(3)  # (3,) the kernel's output, read into floats at once

    def rotation_error_c(R0: np.ndarray, R: np.ndarray) -> list[float]:
        k.log3_of_product(R0, R, w_rot)
        return w_rot.tolist()

    def push_row_c(J: np.ndarray, r: Sequence[float], n: Sequence[float]) -> np.ndarray:
        row = np.empty((1, J.shape[1]))  # (1, nv)
        k.push_row(J, *r, *n, row)
        return row

    def add_inertia_c(tau, a, M, qdot, qdot_prev) -> np.ndarray:
        k.symv_add(tau, a, M, qdot, qdot_prev)
        return tau

    return SmallLaws(rotation_error_c, push_row_c, add_inertia_c)

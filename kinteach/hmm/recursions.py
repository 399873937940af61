"""The scaled forward and backward recursions behind ``inference.forward_backward``.

All sequences are concatenated into one time axis of L samples; at the first sample of each
sequence the transition matrix is replaced by the "reset" ``1 pi^T`` (every state restarts
from pi), which makes the concatenated chain's posteriors exactly those of the independent
sequences ([Rabiner1989] multiple observations).

The scaled forward recursion ``alpha_t = alpha_{t-1} M_t / c_t`` with ``M_t = A diag(b_t)`` is
computed blockwise: the products of the M_t inside blocks of K steps are formed for all blocks
at once, chained across blocks, then the exact scaled recursion is run inside every block at
once from the chained start. So there are about ``3K + 2L/K`` numpy steps instead of L. The
block boundaries are checked against the exact recursion (they disagree where a long
product underflowed relative to its largest entry).
Where the blocks fail their checks, the batched recursion below is tried, then the log-space
one. Like every scaled implementation, the scaled paths drop a state whose probability at some
step is below ~1e-308 of the most probable one; where that leaves no state (forward and
backward disagree beyond float64) the log-space path is used, which is exact.

For many sequences or many states the blocks cost more (N^2 work per sample, N^3 per block in
the scan) than the plain recursion over time with all sequences in parallel
(``batched_alpha_beta``); ``blocked_is_cheaper`` picks one by a cost model.

First of all ``state_sweeps`` is tried: for a left-to-right A the forward recursion of state j
is a first-order recurrence in time whose input is state j-1, so the whole forward pass is N
bidiagonal solves (one per state, in order; LAPACK's ``dgttrs`` runs each as one C loop over
all L samples), the backward pass N more in reverse order. It is exact (the same products and
sums as the step-by-step recursion) and costs ~2N C loops instead of ~L numpy steps, but it
does not renormalise at every step: it is used where every sequence's scaled likelihood stays
above ``SWEEP_FLOOR`` (demos up to ~10^4 samples), else the blocks take over.
"""

from __future__ import annotations

import ctypes
import threading

import numpy as np

#: Block-boundary disagreement (on alphas normalised to sum 1) that triggers the log-space path.
BLOCK_CHECK_TOL = 1e-8
#: Steps per block (the exact recursion runs this many numpy steps; products of up to this
#: many M_t are formed without rescaling, so it is kept short).
BLOCK = 16
#: The sequential (batched) recursion renormalises every this many steps.
RESCALE = 8
#: A block's unnormalised alpha or beta sum below this means precision was lost: fall back.
UNDERFLOW = 1e-250
#: ``state_sweeps`` is trusted where every sequence's scaled likelihood
#: ``P = sum_j alpha_T(j) = sum_j alpha_t(j) beta_t(j)`` (<= 1, the same at every t) is above
#: this: then every state with a posterior above 1e-12 has alpha and beta above 1e-212 (both
#: are <= 1), far from float64's subnormals, and the terms lost to underflow (< 1e-308) are
#: below 1e-96 of them.
SWEEP_FLOOR = 1e-200


def sequence_starts(lengths: np.ndarray) -> np.ndarray:
    """(E,) index of each sequence's first sample on the concatenated axis."""
    lengths = np.asarray(lengths, dtype=np.int64)
    return np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)


#: Scratch arrays up to this many float64 values are kept per thread between calls (EM calls
#: the same shapes every iteration; a fresh large array costs a page fault per 4 kB).
SCRATCH_MAX = 1 << 20
_SCRATCH = threading.local()


def scratch(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised float64 array for temporaries that never leave the calling function,
    reused by the next call with the same name in this thread (fresh above SCRATCH_MAX)."""
    if int(np.prod(shape)) > SCRATCH_MAX:
        return np.empty(shape)
    arrays = _SCRATCH.__dict__.setdefault("arrays", {})
    a = arrays.get(name)
    if a is None or a.shape != shape:
        a = arrays[name] = np.empty(shape)
    return a


def release_scratch() -> None:
    """Drop this thread's scratch arrays (at the end of an EM run)."""
    _SCRATCH.__dict__.pop("arrays", None)


def transition_weights(BsT: np.ndarray, A: np.ndarray, starts: np.ndarray, out=None):
    """The two transition terms of every step t -> t+1 on the concatenated axis.

    Args:
        BsT: (N, L) scaled emissions ``b_j(o_t)``, state-major.
        A: (N, N) left-to-right transition matrix; starts: (E,) first sample of each sequence.
    Returns:
        nPd (N, L-1) ``-a_jj b_j(o_{t+1})`` (negated: the off-diagonal of the systems in
        ``state_sweeps``) and Po (N-1, L-1) ``a_j,j+1 b_{j+1}(o_{t+1})``, both 0 at the steps
        that cross into a new sequence (t + 1 in starts). ``out``: arrays of those shapes to
        write them into.
    """
    cut = starts[1:] - 1  # (E-1,) the step t -> t+1 = start of the next sequence
    nPd, Po = out if out is not None else (None, None)
    nPd = np.multiply(BsT[:, 1:], -np.diagonal(A)[:, None], out=nPd)  # (N, L-1)
    Po = np.multiply(BsT[1:, 1:], np.diagonal(A, 1)[:, None], out=Po)  # (N-1, L-1)
    nPd[:, cut] = 0.0
    Po[:, cut] = 0.0
    return nPd, Po


def state_sweeps(BsT: np.ndarray, nPd: np.ndarray, Po: np.ndarray, starts, ends, pi, out=None):
    """Unnormalised alpha and beta (N, L) by one bidiagonal solve per state and direction.

    With ``Pd = -nPd``, forward ([Rabiner1989] eq. 20 with a bidiagonal A), for every state
    j in order: ``alpha_{t+1}(j) = Pd_t(j) alpha_t(j) + Po_t(j-1) alpha_t(j-1)`` and at each
    sequence's first sample ``alpha_s(j) = pi_j b_j(o_s)`` (Pd, Po are 0 across sequences):
    the lower-bidiagonal system ``(I - diag(Pd(j), -1)) alpha(j) = rhs``, solved by forward
    substitution in one C loop (LAPACK ``dgtts2``/``dgttrs`` on ``U^T`` with L = I; the same
    operations as the step-by-step recursion). Backward (eq. 25), for j in reverse order:
    ``beta_t(j) = Pd_t(j) beta_{t+1}(j) + Po_t(j) beta_{t+1}(j+1)``, ``beta = 1`` at each
    sequence's last sample: the transposed system (``L^T`` with U = I).

    The emissions are scaled per sample (max 1), so alpha and beta are <= 1 and the check
    against ``SWEEP_FLOOR`` is done by the caller on ``sum_j alpha_t(j) beta_t(j)``.
    Returns (alpha, beta), both (N, L) C-contiguous (``out``, when given, is written).
    """
    N, L = BsT.shape
    nPd = np.ascontiguousarray(nPd, dtype=np.float64)  # rows handed to LAPACK by address
    solve = _BandSolver(nPd) if _native_dtbsv() is not None else _BidiagonalSolver(L)
    alpha, beta = out if out is not None else (np.empty((N, L)), np.empty((N, L)))
    for j in range(N):
        a = alpha[j]
        if j == 0:
            a.fill(0.0)
        else:
            a[0] = 0.0
            np.multiply(alpha[j - 1, :-1], Po[j - 1], out=a[1:])
        a[starts] = pi[j] * BsT[j, starts]
        solve(nPd[j], a, forward=True)
    for j in range(N - 1, -1, -1):
        b = beta[j]
        if j == N - 1:
            b.fill(0.0)
        else:
            b[-1] = 0.0
            np.multiply(beta[j + 1, 1:], Po[j], out=b[:-1])
        b[ends] = 1.0
        solve(nPd[j], b, forward=False)
    return alpha, beta


class _BandSolver:
    """The same recurrences as ``_BidiagonalSolver`` by BLAS ``dtbsv``: the unit lower
    bidiagonal band (sub-diagonal e_t) solved forward (``A x = b``) or, transposed, backward
    (``A^T x = b``) in one pass (~2x faster than ``dgtts2``, which also runs an empty second
    sweep and pivot checks: 33 vs 63 us for 5155 samples here). The bands of all states are
    laid out once per sweep; ``e`` must be a row of the ``nPd`` given at construction."""

    def __init__(self, nPd: np.ndarray) -> None:
        fn, int_t = _native_dtbsv()
        N, Lm1 = nPd.shape
        L = Lm1 + 1
        self.band = np.empty((N, L, 2))  # state j: column-major (2, L) band, lda = 2
        self.band[:, :, 0] = 1.0  # the unit diagonal (not read with diag = "U")
        self.band[:, :-1, 1] = nPd
        self.band[:, -1, 1] = 0.0
        self.base = _address(nPd)
        self.row = nPd.strides[0]
        self.fn = fn
        self._n, self._k = ctypes.byref(int_t(L)), ctypes.byref(int_t(1))
        self._lda, self._inc = ctypes.byref(int_t(2)), ctypes.byref(int_t(1))

    def __call__(self, e: np.ndarray, x: np.ndarray, *, forward: bool) -> None:
        """Solve in place; ``e`` a row of nPd (located by address), x (L,) contiguous."""
        j = (_address(e) - self.base) // self.row
        self.fn(b"L", b"N" if forward else b"T", b"U", self._n, self._k,
                _address(self.band[j]), self._lda, _address(x), self._inc)  # fmt: skip


_NATIVE_TBSV: list = []  # [(dtbsv, integer type) or None], filled on first use


def _native_dtbsv():
    """The bundled OpenBLAS's ``dtbsv`` through ctypes (checked on a known system), or None."""
    if _NATIVE_TBSV:
        return _NATIVE_TBSV[0]
    found = None
    try:
        found = _find_native(
            (("scipy_dtbsv_64_", ctypes.c_int64), ("dtbsv_64_", ctypes.c_int64),
             ("scipy_dtbsv_", ctypes.c_int32), ("dtbsv_", ctypes.c_int32)),  # fmt: skip
            _tbsv_works,
            [ctypes.c_char_p] * 3 + [ctypes.c_void_p] * 6,
        )
    except (OSError, AttributeError, ValueError):
        found = None
    _NATIVE_TBSV.append(found)
    return found


def _tbsv_works(fn, int_t) -> bool:
    """The candidate solves a known 4-sample forward and backward recurrence exactly."""
    e = np.array([-0.5, -0.25, -2.0])
    band = np.zeros((4, 2))
    band[:, 0] = 1.0
    band[:-1, 1] = e
    for trans, expect in ((b"N", [1.0, 2.5, 3.625, 11.25]), (b"T", [3.375, 4.75, 11.0, 4.0])):
        x = np.array([1.0, 2.0, 3.0, 4.0])
        n, k, lda, inc = int_t(4), int_t(1), int_t(2), int_t(1)
        fn(b"L", trans, b"U", ctypes.byref(n), ctypes.byref(k), band.ctypes.data,
           ctypes.byref(lda), x.ctypes.data, ctypes.byref(inc))  # fmt: skip
        if not np.array_equal(x, expect):
            return False
    return True


class _BidiagonalSolver:
    """``x_{t+1} = b_{t+1} - e_t x_t`` (forward) or ``x_t = b_t - e_t x_{t+1}`` (backward),
    in place, one C loop: LAPACK's tridiagonal solve ``dgtts2`` (behind ``dgttrs``) with a
    unit diagonal and the other off-diagonal 0, so only the requested recurrence is run.

    LAPACK is reached without importing scipy.linalg (~0.2-0.5 s of import on the project
    machine, more than a whole ``kinteach learn``): through ctypes in the OpenBLAS that scipy's
    or numpy's wheels bundle (``scipy_`` prefix; 32- or 64-bit integers), checked on a small
    system on first use; where no such library is found, scipy's ``dgttrs`` is imported.
    """

    def __init__(self, L: int) -> None:
        self.L = L
        self.one = np.ones(L)
        self.zero = np.zeros(max(L - 1, 1))
        self.du2 = np.zeros(max(L - 2, 1))
        self.c = _native_dgtts2()
        if self.c is not None:
            fn, int_t = self.c
            self.ipiv = np.arange(1, L + 1, dtype=int_t)
            self._n = ctypes.byref(int_t(L))
            self._one = ctypes.byref(int_t(1))
            self._trans = ctypes.byref(int_t(1))  # solve A^T x = b (U^T then L^T)
            self._fixed = [_address(a) for a in (self.one, self.du2, self.ipiv, self.zero)]
        else:
            self.ipiv = np.arange(1, L + 1, dtype=np.int32)

    def __call__(self, e: np.ndarray, x: np.ndarray, *, forward: bool) -> None:
        """Solve in place; e (L-1,) contiguous float64, x (L,) contiguous float64."""
        if self.c is not None:
            one, du2, ipiv, zero = self._fixed
            pe, px = _address(e), _address(x)
            dl, du = (zero, pe) if forward else (pe, zero)
            self.c[0](self._trans, self._n, self._one, dl, one, du, du2, ipiv, px, self._n)
            return
        from scipy.linalg.lapack import dgttrs

        dl, du = (self.zero, e) if forward else (e, self.zero)
        y, _info = dgttrs(dl, self.one, du, self.du2, self.ipiv, x, trans="T", overwrite_b=1)
        if y.__array_interface__["data"][0] != x.__array_interface__["data"][0]:
            x[:] = y


def _address(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


_NATIVE: list = []  # [(dgtts2, integer type) or None], filled on first use


def _native_dgtts2():
    """numpy's bundled LAPACK ``dgtts2`` through ctypes, or None (then scipy is used)."""
    if _NATIVE:
        return _NATIVE[0]
    found = None
    try:
        found = _find_dgtts2()
    except (OSError, AttributeError, ValueError):
        found = None
    _NATIVE.append(found)
    return found


def _find_dgtts2():
    return _find_native(
        (("scipy_dgtts2_64_", ctypes.c_int64), ("dgtts2_64_", ctypes.c_int64),
         ("scipy_dgtts2_", ctypes.c_int32), ("dgtts2_", ctypes.c_int32)),  # fmt: skip
        _works,
        [ctypes.c_void_p] * 10,
    )


def _find_native(names, works, argtypes):
    """The first symbol of ``names`` in a bundled OpenBLAS that passes ``works``, or None."""
    import glob
    import os
    from importlib.util import find_spec

    patterns = []
    for pkg in ("scipy", "numpy"):  # scipy's copy first: its dgtts2 ran ~20 % faster here
        spec = find_spec(pkg)  # locates the package without importing it
        if spec is None or spec.origin is None:
            continue
        here = os.path.dirname(spec.origin)
        patterns += [
            os.path.join(here, os.pardir, f"{pkg}.libs", "*openblas*"),  # Linux, Windows wheels
            os.path.join(here, ".dylibs", "*openblas*"),  # macOS wheels
        ]
    for path in [p for pat in patterns for p in sorted(glob.glob(pat))]:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name, int_t in names:
            fn = getattr(lib, name, None)
            if fn is None:
                continue
            fn.restype = None
            fn.argtypes = argtypes
            if works(fn, int_t):
                return fn, int_t
    return None


def _works(fn, int_t) -> bool:
    """The candidate solves a known 4-sample forward and backward recurrence exactly."""
    e = np.array([-0.5, -0.25, -2.0])
    for trans_fwd, expect in ((True, [1.0, 2.5, 3.625, 11.25]), (False, [3.375, 4.75, 11.0, 4.0])):
        x = np.array([1.0, 2.0, 3.0, 4.0])
        zero, one, du2 = np.zeros(3), np.ones(4), np.zeros(2)
        ipiv = np.arange(1, 5, dtype=int_t)
        dl, du = (zero, e) if trans_fwd else (e, zero)
        n, k, tr = int_t(4), int_t(1), int_t(1)
        args = [dl, one, du, du2, ipiv, x]
        ptrs = [a.ctypes.data for a in args]
        fn(ctypes.byref(tr), ctypes.byref(n), ctypes.byref(k), *ptrs, ctypes.byref(n))
        if not np.array_equal(x, expect):
            return False
    return True


def _normalised(P: np.ndarray) -> np.ndarray:
    return P / P.sum(axis=(1, 2))[:, None, None]


def prefix_products(P: np.ndarray) -> np.ndarray:
    """``S[b] ~ P_0 P_1 ... P_b`` for (n, N, N) matrices, each normalised to sum 1.

    Work-efficient recursive doubling: pair products, recurse on the n/2 pairs, then fill in
    the even prefixes: about 2 log2(n) batched matmuls in all.
    """
    n = P.shape[0]
    if n == 1:
        return P.copy()
    m = n // 2
    Sp = prefix_products(_normalised(P[0 : 2 * m : 2] @ P[1 : 2 * m : 2]))  # S[2j+1]
    S = np.empty_like(P)
    S[0] = P[0]
    S[1 : 2 * m : 2] = Sp
    S[2::2] = _normalised(Sp[: (n - 1) // 2] @ P[2::2])
    return S


def suffix_products(P: np.ndarray) -> np.ndarray:
    """``R[b] ~ P_b ... P_{n-1}``, through ``(P_b ... P_{n-1})^T = P_{n-1}^T ... P_b^T``."""
    return prefix_products(P[::-1].transpose(0, 2, 1))[::-1].transpose(0, 2, 1)


def blocked_alpha_beta(Bs: np.ndarray, reset: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """Scaled alpha (L, N), scales c (L,), backward directions (L, N), or None on failure.

    A must be left-to-right (bidiagonal), so every step is two multiply-adds per state.
    Blocks of K steps tile the concatenated axis; the few steps that restart a sequence are
    patched in place (the rank-one ``1 pi^T diag(b)``).
    """
    L, N = Bs.shape
    K = min(BLOCK, max(1, int(np.sqrt(L))))
    nb = -(-L // K)
    Lp = nb * K
    ad = np.diagonal(A)  # (N,) a_jj
    ao = np.concatenate(([0.0], np.diagonal(A, 1)))  # (N,) a_{j-1,j} at j
    adB = np.ones((Lp, N))
    aoB = np.zeros((Lp, N))
    np.multiply(ad, Bs, out=adB[:L])
    np.multiply(ao, Bs, out=aoB[:L])
    # Layout (step, state, block): the blocks are the fast axis, so every numpy op below is
    # a contiguous pass over all blocks at once. Padding after L is the identity.
    adB = np.ascontiguousarray(adB.reshape(nb, K, N).transpose(1, 2, 0))  # (K, N, nb)
    aoB = np.ascontiguousarray(aoB.reshape(nb, K, N).transpose(1, 2, 0))
    r = np.flatnonzero(reset)
    rk, rb = r % K, r // K  # step and block of each reset
    piB = pi[:, None] * Bs[r].T  # (N, R)
    resets = {k: (rb[rk == k], piB[:, rk == k]) for k in np.unique(rk)}
    with np.errstate(all="ignore"):
        # 1. product of each block's M_t = A diag(b_t), P[col, row, block] (renormalised).
        P = np.zeros((N, N, nb))
        i = np.arange(N)
        P[i, i] = adB[0]
        P[i[1:], i[:-1]] = aoB[0, 1:]
        if 0 in resets:
            b, v = resets[0]
            P[:, :, b] = v[:, None, :]  # 1 pi^T diag(b)
        for k in range(1, K):
            Q = P * adB[k][:, None, :]
            Q[1:] += P[:-1] * aoB[k][1:, None, :]
            if k in resets:
                b, v = resets[k]
                Q[:, :, b] = P[:, :, b].sum(axis=0)[None, :, :] * v[:, None, :]
            P = Q
            if k % 4 == 0:
                P /= P.sum(axis=(0, 1))
        P = _normalised(np.ascontiguousarray(P.transpose(2, 1, 0)))  # (nb, row, col)
        # 2. prefix and suffix products over blocks.
        S = prefix_products(P)  # S[b] ~ P_0 ... P_b
        R = suffix_products(P)  # R[b] ~ P_b ... P_{nb-1}
        a_start = np.empty((N, nb))  # ~ alpha just before block b
        a_start[:, 0] = 1.0
        a_start[:, 1:] = S[:-1].sum(axis=1).T  # ones row vector times S[b-1]
        a_start /= a_start.sum(axis=0)
        v_end = np.empty((N, nb))  # ~ beta at the last step of block b
        v_end[:, -1] = 1.0
        v_end[:, :-1] = R[1:].sum(axis=2).T  # R[b+1] times the ones vector
        v_end /= v_end.sum(axis=0)
        # 3. exact recursions inside all blocks at once, unnormalised (the sums are checked
        #    against underflow), normalised afterwards.
        alpha = np.empty((K + 1, N, nb))
        alpha[0] = a_start
        for k in range(K):
            a = alpha[k]
            v = alpha[k + 1]
            np.multiply(a, adB[k], out=v)
            v[1:] += a[:-1] * aoB[k, 1:]
            if k in resets:
                b, pv = resets[k]
                v[:, b] = a[:, b].sum(axis=0) * pv
        s = alpha.sum(axis=1)  # (K+1, nb)
        c = s[1:] / s[:-1]  # scale of each step
        alpha_n = alpha[1:] / s[1:, None, :]
        beta = np.empty((K + 1, N, nb))
        beta[K] = v_end
        for k in range(K - 1, -1, -1):
            w = beta[k + 1]
            u = beta[k]
            np.multiply(adB[k], w, out=u)
            u[:-1] += aoB[k, 1:] * w[1:]
            if k in resets:
                b, pv = resets[k]
                u[:, b] = (pv * w[:, b]).sum(axis=0)
        sb = beta.sum(axis=1)
        b_prev_end = beta[0] / sb[0]  # ~ beta at the last step of block b-1
        beta_n = beta[1:] / sb[1:, None, :]
    ok = (
        np.all(np.isfinite(alpha_n))
        and np.all(np.isfinite(beta_n))
        and s.min() > UNDERFLOW
        and sb.min() > UNDERFLOW
    )
    if ok and nb > 1:
        ok = np.abs(alpha_n[-1, :, :-1] - a_start[:, 1:]).max() <= BLOCK_CHECK_TOL and (
            np.abs(b_prev_end[:, 1:] - v_end[:, :-1]).max() <= BLOCK_CHECK_TOL
        )
    if not ok:
        return None
    out_a = alpha_n.transpose(2, 0, 1).reshape(Lp, N)[:L]
    out_b = beta_n.transpose(2, 0, 1).reshape(Lp, N)[:L]
    out_c = c.T.reshape(Lp)[:L]
    return out_a, out_c, out_b


def batched_alpha_beta(Bs: np.ndarray, lengths: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """As ``blocked_alpha_beta``, by the sequential recursion over time with all sequences in
    parallel (padded; padding is the identity). Cheaper than the blocks for many sequences or
    many states (the block products cost N^2 per sample, their scan N^3 per block)."""
    L, N = Bs.shape
    E, T = len(lengths), int(lengths.max())
    starts = sequence_starts(lengths)
    tt = np.arange(T)
    pad = tt[:, None] >= lengths[None, :]  # (T, E)
    pos = np.where(pad, 0, starts[None, :] + tt[:, None])  # (T, E)
    Bb = Bs[pos].transpose(0, 2, 1)  # (T, N, E)
    ad = np.diagonal(A)[None, :, None]
    ao = np.concatenate(([0.0], np.diagonal(A, 1)))[None, :, None]
    adB = np.where(pad[:, None, :], 1.0, ad * Bb)
    aoB = np.where(pad[:, None, :], 0.0, ao * Bb)
    raw = {}
    with np.errstate(all="ignore"):
        alpha = np.empty((T, N, E))
        alpha[0] = pi[:, None] * Bb[0]
        for t in range(1, T):
            a, v = alpha[t - 1], alpha[t]
            np.multiply(a, adB[t], out=v)
            v[1:] += a[:-1] * aoB[t, 1:]
            if t % RESCALE == 0:
                raw[t] = v.sum(axis=0)
                v /= raw[t]
        s_fin = alpha.sum(axis=1)  # (T, E)
        s_raw = s_fin.copy()
        for t, v in raw.items():
            s_raw[t] = v
        c = np.empty((T, E))
        c[0] = s_raw[0]
        c[1:] = s_raw[1:] / s_fin[:-1]
        alpha /= s_fin[:, None, :]
        beta = np.empty((T, N, E))
        beta[T - 1] = 1.0
        for t in range(T - 2, -1, -1):
            w, u = beta[t + 1], beta[t]
            np.multiply(adB[t + 1], w, out=u)
            u[:-1] += aoB[t + 1, 1:] * w[1:]
            if t % RESCALE == 0:
                u /= u.sum(axis=0)
        sb = beta.sum(axis=1)
        beta /= sb[:, None, :]
    ok = (
        np.all(np.isfinite(alpha))
        and np.all(np.isfinite(beta))
        and min(s_raw.min(), s_fin.min()) > UNDERFLOW
        and sb.min() > UNDERFLOW
    )
    if not ok:
        return None
    valid = ~pad
    idx = pos[valid]
    out_a = np.empty((L, N))
    out_b = np.empty((L, N))
    out_c = np.empty(L)
    out_a[idx] = alpha.transpose(0, 2, 1)[valid]
    out_b[idx] = beta.transpose(0, 2, 1)[valid]
    out_c[idx] = c[valid]
    return out_a, out_c, out_b


def blocked_is_cheaper(L: int, N: int, lengths: np.ndarray) -> bool:
    """Cost model in ns, fitted on a 2-core x86 machine: the blocks cost ~30 ns per sample and
    state^2 (memory-bound passes) plus their scan and ~2 us per numpy call; the batched
    recursion ~10 us per time step plus ~130 ns per sequence-state per step."""
    K = min(BLOCK, max(1, int(np.sqrt(L))))
    nb = L / K
    blocked = 30 * L * N * N + 2 * nb * N**3 + 2000 * (10 * K + 8 * np.log2(nb + 1))
    batched = int(lengths.max()) * (10_000 + 130 * len(lengths) * N)
    return blocked < batched


def is_left_to_right(A: np.ndarray) -> bool:
    """True when ``a_ij = 0`` unless ``j in {i, i+1}`` (A bidiagonal)."""
    off = np.array(A, dtype=float)  # (N, N) copy
    i = np.arange(off.shape[0])
    off[i, i] = 0.0
    off[i[:-1], i[1:]] = 0.0
    return not off.any()


def log_alpha_beta(logB: np.ndarray, reset: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """Log-space sequential recursion: log alpha (L, N), log beta (L, N)."""
    L, N = logB.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        return _log_alpha_beta_loop(logB, reset, np.log(pi), np.log(A))


def _log_alpha_beta_loop(logB, reset, logpi, logA):
    L, N = logB.shape
    la = np.empty((L, N))
    lb = np.empty((L, N))
    for t in range(L):
        if reset[t]:  # restart from pi, carrying the log-probability of the sequences before
            if t == 0:
                la[t] = logpi + logB[t]
            else:
                m = la[t - 1].max()
                la[t] = logpi + logB[t] + m + np.log(np.exp(la[t - 1] - m).sum())
        else:
            x = la[t - 1][:, None] + logA  # (N, N)
            m = x.max(axis=0)
            mf = np.where(np.isfinite(m), m, 0.0)
            la[t] = logB[t] + mf + np.log(np.exp(x - mf).sum(axis=0))
    lb[L - 1] = 0.0
    for t in range(L - 2, -1, -1):
        if reset[t + 1]:
            y = logpi + logB[t + 1] + lb[t + 1]
            m = y.max()
            lb[t] = m + np.log(np.exp(y - m).sum())
        else:
            y = logA + (logB[t + 1] + lb[t + 1])[None, :]  # (N, N)
            m = y.max(axis=1)
            mf = np.where(np.isfinite(m), m, 0.0)
            lb[t] = mf + np.log(np.exp(y - mf[:, None]).sum(axis=1))
    return la, lb

"""The task transition rule of [Saveriano2015] Table I, with filtering, hysteresis and dwell.

On the norm ``f = ||f_e||`` of the estimated external force (N):

=================  ==========================  =========
``f < f_i``        ``T1 = [T_ee]``             index 0
``f_i <= f < f_s`` ``T2 = [T_ee, T_ic]``       index 1
``f_s <= f``       ``T3 = [T_ic, T_ee]``       index 2
=================  ==========================  =========

The same index selects ``[T_ee, T_elbow]``, ``[T_ee, T_ic, T_elbow]``, ``[T_ic, T_ee, T_elbow]``
when a null-space primitive runs (:data:`kinteach.control.tasks.DEFINITIONS_NULLSPACE`).

Against chatter (an estimated force is noisy and a teacher's push hovers near a threshold):

1. **Low-pass.** ``f`` first passes a first-order filter with time constant ``tau_filter``
   (default 50 ms), discretized exactly: ``f_f <- a f_f + (1 - a) f``, ``a = exp(-dt / tau)``.
2. **Hysteresis.** Rising needs the filtered force to reach a threshold (``f_i`` or ``f_s``);
   falling needs it below that threshold minus ``hysteresis`` (default 3 N): a band of
   ``hysteresis`` N where the index holds.
3. **Dwell.** After a change the index holds for at least ``dwell`` seconds (default 50 ms,
   less than the TTC's 0.3 s transition so a push is followed promptly).
4. **Release time.** Rising is immediate; falling needs the filtered force to stay below the
   falling threshold for ``release`` seconds without a break (default 1 s). A force that
   hovers around a threshold with dips shorter than that (a hand's tremor, a noisy estimate)
   does not drop the index.
5. **Priority latch** (``latch``, default on). Once ``T_ic`` leads (index 2), the teacher keeps
   the priority until the force falls below ``f_i - hysteresis`` (they let go), not merely
   below ``f_s - hysteresis``. Why: under ``[T_ic, T_ee]`` the robot yields to the teacher at
   ``c f_e``, so a hand that holds a point sees its force *fall* as the robot arrives; without
   the latch the index falls to ``T2``, ``T_ee`` pulls the robot back, the force rises past
   ``f_s`` again: a limit cycle (measured on a-goal's taught runs with the earlier rule:
   64-72 transitions in 9 s, ~2.5 Hz, the force oscillating 14-15 N), which a person feels as
   the arm alternating between stiff and yielding. Hysteresis and dwell alone only slow it
   (filter 0.2 s, hysteresis 4.5 N, dwell 0.5 s: 14 transitions). With the latch and a 0.5 s
   release: 14 (the hand's force decays below ``f_i`` as the reference slows); with the
   defaults (filter 50 ms, hysteresis 3 N, release 1 s, latch): 2 (``T1 -> T2 -> T3``, held
   to the end, final weights ``e_3``). The price: a deliberate release is acted on 1 s late
   (for that second ``T_ic`` stays first with a fading force, which holds the contact point
   still along the last push direction while ``T_ee`` acts across it). Grasp and release by
   touch (``kinteach.control.grasp``) do not wait for it: the controller ends such a touch,
   and falls back to ``T1``, as soon as :attr:`TransitionRule.releasing`.

``f_i = f_s`` removes ``T2``: a push above the threshold puts ``T_ic`` first directly.
"""

from __future__ import annotations

import math

from kinteach.errors import InputError


class TransitionRule:
    """Table I of [Saveriano2015] as a stepping object: ``step(f_norm) -> index (0, 1, 2)``.

    Args:
        f_i: insertion threshold, N (``T_ic`` enters below ``T_ee``).
        f_s: switching threshold, N (``T_ic`` gets priority); ``f_s >= f_i``.
        hysteresis: width of the band below each threshold where the index holds, N;
            ``0 <= hysteresis < f_i`` (so free motion can always be reached again).
        tau_filter: time constant of the first-order force filter, s (0: no filter).
        dwell: minimum time between two index changes, s.
        dt: step period, s.
        release: time the force must stay below a falling threshold before the index falls, s.
        latch: once at index 2, fall only below ``f_i - hysteresis`` (the module docstring).
    """

    def __init__(
        self,
        f_i: float = 5.0,
        f_s: float = 15.0,
        hysteresis: float = 3.0,
        tau_filter: float = 0.05,
        dwell: float = 0.05,
        dt: float = 0.001,
        release: float = 1.0,
        latch: bool = True,
    ) -> None:
        checks = (
            ("f_i", f_i, f_i > 0.0, "> 0 N"),
            ("f_s", f_s, f_s >= f_i, f">= f_i = {f_i} N"),
            ("hysteresis", hysteresis, 0.0 <= hysteresis < f_i, f"in [0, f_i = {f_i}) N"),
            ("tau_filter", tau_filter, tau_filter >= 0.0, ">= 0 s"),
            ("dwell", dwell, dwell >= 0.0, ">= 0 s"),
            ("dt", dt, dt > 0.0, "> 0 s"),
            ("release", release, release >= 0.0, ">= 0 s"),
        )
        for name, value, ok, allowed in checks:
            if not (math.isfinite(value) and ok):
                raise InputError(f"transition rule {name} = {value!r}: must be {allowed}")
        self.f_i, self.f_s, self.hysteresis = float(f_i), float(f_s), float(hysteresis)
        self.tau_filter, self.dwell, self.dt = float(tau_filter), float(dwell), float(dt)
        self._a = math.exp(-dt / tau_filter) if tau_filter > 0.0 else 0.0
        self._dwell_steps = int(math.ceil(dwell / dt - 1e-9))
        self.release, self.latch = float(release), bool(latch)
        self._release_steps = int(math.ceil(release / dt - 1e-9))
        self.reset()

    def reset(self) -> None:
        """Back to free motion (index 0) with a zero filtered force."""
        self._f = 0.0
        self._index = 0
        self._hold = 0  # steps the current index must still be held
        self._low = 0  # consecutive steps the force has asked for a lower index

    @property
    def index(self) -> int:
        """Current definition index (0, 1, 2)."""
        return self._index

    @property
    def releasing(self) -> bool:
        """Whether the force asks for a lower index and the release time is running (a touch
        that has ended, as far as the force says, whose index has not fallen yet)."""
        return self._low > 0

    @property
    def filtered_force(self) -> float:
        """The low-pass filtered force norm, N."""
        return self._f

    def level(self, f: float) -> int:
        """Table I index of a force ``f`` (N) given the current index, with hysteresis."""
        up = 0 if f < self.f_i else (1 if f < self.f_s else 2)
        if up > self._index:
            return up
        h = self.hysteresis
        down = 0 if f < self.f_i - h else (1 if f < self.f_s - h else 2)
        if self.latch and self._index == 2 and down == 1:
            down = 2  # T_ic keeps the lead until the teacher lets go
        return down if down < self._index else self._index

    def step(self, f_norm: float) -> int:
        """Filter one force sample (N, >= 0) and return the definition index for this step."""
        self._f = self._a * self._f + (1.0 - self._a) * f_norm
        if self._hold > 0:
            self._hold -= 1
            return self._index
        new = self.level(self._f)
        if new < self._index:
            self._low += 1
            if self._low < self._release_steps:  # not low for long enough yet
                return self._index
        else:
            self._low = 0
        if new != self._index:
            self._index = new
            self._low = 0
            self._hold = max(self._dwell_steps - 1, 0)  # next change >= dwell later
        return self._index

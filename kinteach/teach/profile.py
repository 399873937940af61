"""Scripted force profiles and the low-pass filter their command passes through.

A ``[[force]]`` entry is a magnitude profile m(t) (N) along a fixed unit direction:

- ``step``: m(t) = F for start <= t < stop, else 0.
- ``ramp``: a trapezoid: rises linearly from 0 at ``start`` to F at ``start + ramp``, holds, and
  falls linearly to 0 at ``stop`` (``2 ramp <= stop - start``; without ``stop`` it only rises).
- ``pulse``: a raised-cosine (Hann) bump over [start, stop] (``stop`` required):
  m(t) = F (1 - cos(2 pi (t - start) / (stop - start))) / 2, peak F at mid-window.

Optionally the command passes a low-pass filter ([Lee2011] VI: "a step response of a second
order filter with a cutoff frequency of 1 Hz"):

- order 1: H(s) = w / (s + w);
- order 2, critically damped: H(s) = w^2 / (s + w)^2, both poles at -w.

**Convention**: ``cutoff_hz`` sets the pole, w = 2 pi cutoff_hz (rad/s). For order 2 the -3 dB
frequency is then sqrt(sqrt(2) - 1) w ~= 0.644 w, i.e. 0.644 Hz for cutoff_hz = 1. The analytic
step response of amplitude F is F (1 - (1 + w t) e^{-w t}) (order 2) and F (1 - e^{-w t})
(order 1) (``step_response``).

``LowPassFilter`` is the exact zero-order-hold discretisation of that state-space model with step
dt (closed-form matrices, checked against ``scipy.linalg.expm``), stepped with plain floats so a
1 kHz loop pays well under a microsecond per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

PROFILES = ("step", "ramp", "pulse")
DEFAULT_RAMP_S = 1.0  # s, rise (and fall) time of a ``ramp`` profile when ``ramp`` is not given


@dataclass(frozen=True, slots=True)
class FilterSpec:
    """A low-pass on a force command: ``order`` 1 or 2, pole at w = 2 pi ``cutoff_hz`` (Hz)."""

    order: int
    cutoff_hz: float

    @property
    def omega(self) -> float:
        """The pole magnitude w = 2 pi cutoff_hz, rad/s."""
        return 2.0 * math.pi * self.cutoff_hz


@dataclass(frozen=True, slots=True)
class ForceProfile:
    """An unfiltered magnitude profile m(t), N (see the module docstring for the shapes).

    Attributes:
        kind: "step" | "ramp" | "pulse".
        amplitude: F, N (>= 0).
        start: s.
        stop: s, or None for "until the end of the run".
        ramp: rise/fall time of a "ramp" profile, s.
    """

    kind: str
    amplitude: float
    start: float
    stop: float | None = None
    ramp: float = DEFAULT_RAMP_S

    def __post_init__(self) -> None:
        if self.kind not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {self.kind!r}")
        if self.kind == "pulse" and self.stop is None:
            raise ValueError("a pulse profile needs a stop time")
        if self.stop is not None and self.stop <= self.start:
            raise ValueError(f"stop ({self.stop}) must be after start ({self.start})")
        if self.kind == "ramp":
            if self.ramp <= 0:
                raise ValueError(f"ramp must be > 0 s, got {self.ramp}")
            if self.stop is not None and 2 * self.ramp > self.stop - self.start:
                raise ValueError(
                    f"ramp ({self.ramp} s) must be at most half of stop - start "
                    f"({self.stop - self.start} s)"
                )

    def magnitude(self, t: float) -> float:
        """m(t), N, unfiltered."""
        if t < self.start or (self.stop is not None and t >= self.stop):
            return 0.0
        F = self.amplitude
        if self.kind == "step":
            return F
        if self.kind == "pulse":
            T = self.stop - self.start  # type: ignore[operator]
            return 0.5 * F * (1.0 - math.cos(2.0 * math.pi * (t - self.start) / T))
        up = (t - self.start) / self.ramp
        down = math.inf if self.stop is None else (self.stop - t) / self.ramp
        return F * min(1.0, up, down)


def step_response(order: int, omega: float, tau: float) -> float:
    """Unit step response of the order-1 or critically damped order-2 low-pass at tau s after
    the step: 1 - e^{-w tau} or 1 - (1 + w tau) e^{-w tau}; 0 for tau < 0."""
    if tau < 0:
        return 0.0
    e = math.exp(-omega * tau)
    if order == 1:
        return 1.0 - e
    if order == 2:
        return 1.0 - (1.0 + omega * tau) * e
    raise ValueError(f"filter order must be 1 or 2, got {order}")


def discrete_filter(order: int, omega: float, dt: float) -> tuple[list[list[float]], list[float]]:
    """Exact ZOH discretisation (Ad, Bd) of the low-pass, x_{k+1} = Ad x_k + Bd u_k, y = x[0].

    Continuous model: order 1: x' = -w x + w u; order 2: x = [y, y'],
    x' = [[0, 1], [-w^2, -2 w]] x + [0, w^2] u. Closed form with e = exp(-w dt):
    order 2: Ad = e [[1 + w dt, dt], [-w^2 dt, 1 - w dt]], Bd = [1 - (1 + w dt) e, w^2 dt e]
    (Bd is the state's unit-step response after dt).
    """
    if not (omega > 0 and dt > 0):
        raise ValueError(f"omega and dt must be > 0, got {omega}, {dt}")
    e = math.exp(-omega * dt)
    if order == 1:
        return [[e]], [1.0 - e]
    if order == 2:
        wd = omega * dt
        Ad = [[e * (1.0 + wd), e * dt], [-e * omega * wd, e * (1.0 - wd)]]
        Bd = [1.0 - (1.0 + wd) * e, omega * wd * e]
        return Ad, Bd
    raise ValueError(f"filter order must be 1 or 2, got {order}")


class LowPassFilter:
    """The discretised low-pass, stepped once per control step with the held input u_k.

    ``output()`` is y_k = x_k[0] (responds to inputs up to step k-1), ``step(u)`` advances to k+1.
    With a step applied at sample j, y_{j+n} equals the analytic step response at n dt exactly
    (up to rounding), since the input is piecewise constant over each step.
    """

    __slots__ = ("order", "_a", "_b", "_x0", "_x1")

    def __init__(self, spec: FilterSpec, dt: float) -> None:
        self.order = spec.order
        Ad, Bd = discrete_filter(spec.order, spec.omega, dt)
        self._a = tuple(v for row in Ad for v in row)
        self._b = tuple(Bd)
        self._x0 = 0.0
        self._x1 = 0.0

    def output(self) -> float:
        """y_k, in the input's units."""
        return self._x0

    def step(self, u: float) -> None:
        """Advance one dt with input u held over the step."""
        if self.order == 1:
            self._x0 = self._a[0] * self._x0 + self._b[0] * u
            return
        a00, a01, a10, a11 = self._a
        x0, x1 = self._x0, self._x1
        self._x0 = a00 * x0 + a01 * x1 + self._b[0] * u
        self._x1 = a10 * x0 + a11 * x1 + self._b[1] * u

"""The closed loop: tracking, compliance, divergence, Ctrl-C, determinism."""

from __future__ import annotations

import io

import numpy as np
import pytest

from kinteach.errors import DivergenceError, InputError
from kinteach.sim.config import SETTLE_S, RunConfig

POSITION_TRACKING_TOL_M = 1e-3  # the brief's bound for stiff joint control without a teacher
COMPLIANCE_REL_TOL = 0.05  # f/S within 5 %: damping lambda, posture term and residual motion
PUSH_N = 20.0
S_N_PER_M = 200.0  # [Saveriano2015] footnote 3


def _push_script(tmp_path, magnitude=PUSH_N, frame="ee", start=0.0):
    p = tmp_path / f"push_{frame}_{magnitude:g}.toml"
    p.write_text(
        f'name = "push"\n[[force]]\nframe = "{frame}"\nstart = {start}\n'
        f'direction = [0.0, 0.0, -1.0]\nmagnitude = {magnitude}\nprofile = "step"\n'
    )
    return p


def _run(config, log=True, progress=None):
    from kinteach.record import open_run_log
    from kinteach.sim.loop import simulate

    buf = io.BytesIO()
    if not log:
        return simulate(config, None, progress), b""
    from kinteach.sim.setup import prepare

    setup = prepare(config)
    with open_run_log(buf, metadata=setup.metadata, urdf_text=setup.robot.urdf_text) as w:
        result = simulate(setup, w, progress)
    return result, buf.getvalue()


def test_position_control_tracks_the_primitive_within_1mm(moving_primitive) -> None:
    """No teacher: stiff joint control keeps the EE within 1 mm of the primitive's reference."""
    result, _ = _run(RunConfig("lwr4", moving_primitive, controller="position"), log=False)
    assert result.status == "ok"
    ee = result.summary["frames"]["ee"]
    assert ee["error_max_m"] < POSITION_TRACKING_TOL_M
    assert result.summary["interaction"] == []


def test_default_duration_is_generated_duration_plus_settling(moving_primitive) -> None:
    """--duration defaults to the primitive's generated duration + SETTLE_S."""
    from kinteach.hmm import generate
    from kinteach.sim.setup import prepare

    traj = generate(moving_primitive.model, dt=0.001)
    setup = prepare(RunConfig("lwr4", moving_primitive, controller="position"))
    assert setup.duration == pytest.approx(traj.t[-1] - traj.t[0] + SETTLE_S, abs=1e-9)


def test_impedance_yields_f_over_s_under_a_steady_push(still_primitive, tmp_path) -> None:
    """A steady 20 N push down on the EE displaces it by f / S = 0.1 m (impedance, S = 200)."""
    cfg = RunConfig(
        "lwr4",
        still_primitive,
        controller="impedance",
        teach_script=_push_script(tmp_path),
        duration=3.0,
    )
    result, data = _run(cfg)
    from kinteach.record import RunLog

    log = _open(data, tmp_path)
    t, pos, ref = log.frame_trajectory("ee")
    late = t > 2.5
    dz = float(np.mean(ref[late, 2] - pos[late, 2]))
    assert dz == pytest.approx(PUSH_N / S_N_PER_M, rel=COMPLIANCE_REL_TOL)
    (window,) = result.summary["interaction"]
    assert window["frame"] == "ee" and window["start"] == 0.0
    assert window["force_max_n"] == pytest.approx(PUSH_N)
    _, mask = log.interaction_mask("ee")
    assert mask.all()
    assert isinstance(log, RunLog)


def _open(data: bytes, tmp_path):
    from kinteach.record import RunLog

    p = tmp_path / "run.mcap"
    p.write_bytes(data)
    return RunLog.open(p)


def test_absurd_gains_diverge_with_a_readable_log(still_primitive, tmp_path) -> None:
    """Kp = 1e7 Nm/rad is unstable at 1 ms: DivergenceError, log status 'diverged' + summary."""
    from kinteach.record import open_run_log
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    cfg = RunConfig(
        "lwr4",
        still_primitive,
        controller="position",
        controller_options={"kp": 1e7, "kd": 0.0},
        duration=1.0,
    )
    setup = prepare(cfg)
    path = tmp_path / "div.mcap"
    with (
        pytest.raises(DivergenceError, match="diverged") as info,
        open_run_log(path, metadata=setup.metadata) as w,
    ):
        simulate(setup, w)
    assert info.value.exit_code == 3
    assert "\n" not in str(info.value)
    from kinteach.record import RunLog, open_run_log

    log = RunLog.open(path)
    assert log.status == "diverged"
    assert log.summary["status"] == "diverged"
    assert 0 < log.summary["steps"] < 1000


class _BreaksAt:
    """A controller that, at ``t_break``, finds the simulator's state non-finite (``nan``) or
    not, and fails as an SVD on a NaN Jacobian does (ArithmeticError)."""

    def __init__(self, inner, loop, t_break: float, nan: bool) -> None:
        self.inner, self.loop, self.t_break, self.nan = inner, loop, t_break, nan

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def step(self, t: float, q, qd):
        if t >= self.t_break:
            if self.nan:
                self.loop.d.qpos[:] = np.nan
            raise ArithmeticError("prioritized_solve: the SVD did not converge")
        return self.inner.step(t, q, qd)


@pytest.mark.parametrize("nan", [True, False])
def test_a_numeric_breakdown_on_a_nan_state_is_a_divergence(still_primitive, nan) -> None:
    """An ArithmeticError from the controller while the state is non-finite ends the run as
    'diverged' (what the next monitor check would say); with a finite state it is a bug and
    propagates unchanged."""
    from kinteach.sim.loop import _Loop
    from kinteach.sim.setup import prepare

    setup = prepare(RunConfig("lwr4", still_primitive, controller="ttc", duration=0.3))
    setup.controller = breaks = _BreaksAt(setup.controller, None, 0.1, nan)
    loop = breaks.loop = _Loop(setup, None, None)
    if nan:
        with pytest.raises(DivergenceError, match="non-finite state at t = 0.100 s") as info:
            loop.run()
        assert info.value.result.summary["status"] == "diverged"
        assert "\n" not in str(info.value)
    else:
        with pytest.raises(ArithmeticError, match="SVD"):
            loop.run()


def test_keyboard_interrupt_leaves_a_readable_log(still_primitive, tmp_path) -> None:
    """Ctrl-C (raised from the progress callback at 0.3 s) closes the log as 'interrupted'."""
    from kinteach.record import RunLog, open_run_log
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    def progress(t: float, duration: float) -> None:
        if t >= 0.3:
            raise KeyboardInterrupt

    setup = prepare(RunConfig("lwr4", still_primitive, controller="impedance", duration=2.0))
    path = tmp_path / "int.mcap"
    with pytest.raises(KeyboardInterrupt), open_run_log(path, metadata=setup.metadata) as w:
        simulate(setup, w, progress)
    log = RunLog.open(path)
    assert log.status == "interrupted"
    assert log.summary["steps"] == 300
    t, _, _ = log.frame_trajectory("ee")
    assert t[-1] == pytest.approx(0.3)  # the interrupted step was logged, not integrated


def test_same_inputs_give_byte_identical_logs(moving_primitive, tmp_path) -> None:
    """Two runs of the same inputs write the same MCAP bytes; summaries differ only in RTF."""
    cfg = RunConfig(
        "lwr4",
        moving_primitive,
        controller="impedance",
        teach_script=_push_script(tmp_path, magnitude=8.0, start=0.2),
        duration=0.6,
    )
    r1, b1 = _run(cfg)
    r2, b2 = _run(cfg)
    assert b1 == b2
    s1 = {k: v for k, v in r1.summary.items() if k != "realtime_factor"}
    s2 = {k: v for k, v in r2.summary.items() if k != "realtime_factor"}
    assert s1 == s2
    assert "realtime_factor" not in _open(b1, tmp_path).summary


def test_bad_inputs_are_input_errors(moving_primitive, tmp_path, monkeypatch) -> None:
    """Unknown controller names, unavailable controllers and missing files: InputError."""
    from kinteach.sim import controllers
    from kinteach.sim.setup import prepare

    # a plugin whose module is missing (ttc and tube have landed: point one at no module)
    missing = controllers._plugin("ttc", "kinteach.control.no_such_controller_module")
    monkeypatch.setitem(controllers.CONTROLLERS, "ttc", missing)
    with pytest.raises(InputError, match="not available in this build"):
        prepare(RunConfig("lwr4", moving_primitive, controller="ttc"))
    with pytest.raises(InputError, match="unknown controller"):
        prepare(RunConfig("lwr4", moving_primitive, controller="pid"))
    with pytest.raises(InputError, match="no such"):
        prepare(RunConfig("lwr4", tmp_path / "missing.json"))
    with pytest.raises(InputError):
        prepare(RunConfig("lwr4", moving_primitive, teach_script=tmp_path / "missing.toml"))

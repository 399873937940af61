"""Shared steps of the seed 000 experiments (a-*): learn, run, refine, each through files.

Every step is the library call behind one CLI command and writes the file that command would
write into the experiment's folder, so a folder is also a worked shell pipeline:

========================  ===============================================================
step                      the same as
========================  ===============================================================
``learn_pick``            ``kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json``
``run_logged``            ``kinteach run --robot lwr4 --primitive P --controller C
                          [--teach-script S] [--scene F] [--nullspace Q] -o NAME.mcap
                          --demo-out NAME.csv --json > NAME.json``
``refine_step``           ``kinteach refine P NAME.mcap --eta ETA -o P'.json``
``learn_from_run``        ``kinteach learn NAME.mcap --frame elbow ...`` (a null-space primitive)
========================  ===============================================================
"""

from __future__ import annotations

import importlib.util
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

from kinteach.errors import InputError
from kinteach.resources import data_dir

PICK_GOAL = (-0.6, 0.14, 0.027)  # m, [Saveriano2015] V-A p
NEW_GOAL = (-0.5, 0.006, 0.027)  # m, [Saveriano2015] V-A p_bar
N_BATCH_DEMOS = 5  # [Saveriano2015] V-A: "learned in batch mode from 5 demonstrations"
N_STATES = 7  # [Saveriano2015] V-A: 7 hidden states, 1 Gaussian each
ROBOT = "lwr4"


class PaperSettings(TypedDict):
    """``learn_primitive``'s keywords for the papers' settings (``**`` them into the call)."""

    time: str
    blend: str


#: The papers learn on raw seconds and generate with eq. 1 as printed; the experiments that
#: reproduce them do too (kinteach's defaults are aligned time and the smooth blend).
PAPER_SETTINGS: PaperSettings = {"time": "raw", "blend": "eq1"}
#: What each report says of them.
PAPER_NOTE = (
    "primitives learned on raw time and generated with [Lee2011] eq. 1 as printed (the papers' "
    "settings; kinteach's defaults are aligned time and the smooth blend)"
)
TTC_MODULE = "kinteach.control.ttc_controller"
#: [Saveriano2015] III-A: seed 000 generates its references with the duration-based method
#: (docs/design.md 4.2); the a-* runs do too (``kinteach run --method duration``).
PAPER_METHOD = "duration"


def paper_settings(blend: str | None = None) -> PaperSettings:
    """:data:`PAPER_SETTINGS` (a new dict) with ``blend`` in place of eq. 1 when given."""
    return {**PAPER_SETTINGS, "blend": blend or PAPER_SETTINGS["blend"]}


def shipped(folder: str, name: str) -> Path:
    """A shipped data file (``shipped("teach", "new_goal.toml")``)."""
    return data_dir(folder) / name


def pick_demo_paths(n: int = N_BATCH_DEMOS) -> list[Path]:
    """The first ``n`` shipped pick-and-place demonstrations."""
    return [shipped("demos", f"pick/demo_{i:02d}.csv") for i in range(n)]


def ttc_available() -> bool:
    """Whether the TTC controller plugin is in this build."""
    return importlib.util.find_spec(TTC_MODULE) is not None


def require_ttc(experiment: str) -> None:
    """InputError naming the missing module when TTC is not in this build."""
    if not ttc_available():
        raise InputError(
            f"experiment {experiment} needs the ttc controller ({TTC_MODULE}), which this "
            "build does not have yet"
        )


class CpuClock:
    """CPU time of this process since construction [s] (``elapsed``)."""

    def __init__(self) -> None:
        self._t0 = time.process_time()

    @property
    def elapsed(self) -> float:
        return time.process_time() - self._t0


def learn_pick(
    out_dir: Path, *, n_demos: int = N_BATCH_DEMOS, name: str = "pick", blend: str | None = None
) -> tuple:
    """Learn the pick-and-place primitive and save it as ``pick.r1.json``; ``blend`` overrides
    :data:`PAPER_SETTINGS`' (``"smooth"``: kinteach's compact blend, ``kinteach.hmm.blend``).

    Returns ``(primitive, path, fit_report, demos)``.
    """
    from kinteach.demo.readers import read_demo
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import learn_primitive

    demos = [read_demo(p) for p in pick_demo_paths(n_demos)]
    settings = paper_settings(blend)
    prim, fit = learn_primitive(demos, n_states=N_STATES, n_gaussians=1, name=name, **settings)
    path = out_dir / f"{name}.r1.json"
    save_primitive(prim, path, force=True)
    return prim, path, fit, demos


@dataclass(frozen=True, slots=True)
class RunFiles:
    """A finished run: its result and the files it wrote (log, taught-motion CSV, summary)."""

    name: str
    result: Any  # kinteach.sim.RunResult
    log: Path
    demo_csv: Path
    summary_json: Path

    @property
    def summary(self) -> Mapping[str, Any]:
        return self.result.summary


def run_logged(
    out_dir: Path,
    name: str,
    *,
    primitive: Any,
    controller: str,
    teach_script: Any = None,
    scene: Any = None,
    nullspace: Any = None,
    duration: float | None = None,
    controller_options: Mapping[str, Any] | None = None,
    method: str = PAPER_METHOD,
) -> RunFiles:
    """``kinteach run ... --method METHOD -o NAME.mcap --demo-out NAME.csv --json > NAME.json``
    in ``out_dir`` (``method``: the reference's generation, seed 000's by default)."""
    from kinteach.api import simulate_run
    from kinteach.sim.taught import write_taught_csv

    log_path = out_dir / f"{name}.mcap"
    result = simulate_run(ROBOT, primitive, controller=controller, duration=duration,
                          teach_script=teach_script, log=log_path,
                          controller_options=controller_options, nullspace=nullspace,
                          scene=scene, method=method)  # fmt: skip
    csv_path = out_dir / f"{name}.csv"
    write_taught_csv(result.taught, csv_path, force=True)
    js = write_summary(out_dir / f"{name}.json", result.summary)
    return RunFiles(name, result, log_path, csv_path, js)


def write_summary(path: Path, summary: Mapping[str, Any]) -> Path:
    """``kinteach run --json > PATH``: a run's summary as indented, key-sorted JSON."""
    path.write_text(json.dumps(dict(summary), indent=1, sort_keys=True, default=str) + "\n")
    return path


def refine_step(
    prim: Any,
    demo: Any,
    *,
    eta: float,
    out_path: Path,
    window: Any = "auto",
    dims: Sequence[str] | None = None,
) -> tuple[Any, Any]:
    """``kinteach refine P DEMO --eta ETA [--dims D] -o OUT``; returns ``(new primitive,
    RefineReport)``."""
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import refine_primitive

    new, rep = refine_primitive(prim, demo, eta=eta, window=window, dims=dims)
    save_primitive(new, out_path, force=True)
    return new, rep


def generated(prim: Any, dt: float | None = None, method: str = PAPER_METHOD) -> Any:
    """The primitive's generated trajectory (seed 000's duration method by default, as the
    runs' references)."""
    from kinteach.hmm import generate

    return generate(prim.model, dt=dt, method=method)


def run_generation(out_dir: Path) -> dict[str, dict[str, Any]]:
    """Per run log in ``out_dir`` (by name): the generation method of its references and the
    time axis of each primitive it ran (``{frame: axis}``), read from the log's metadata."""
    from kinteach.record import RunLog

    out = {}
    for log in sorted(Path(out_dir).glob("*.mcap")):
        cfg = json.loads(RunLog.open(log).metadata.get("config", "{}"))
        out[log.stem] = {
            "method": cfg.get("method", "continuous"),
            "time_axis": {p["frame"]: p.get("time_axis", "raw") for p in cfg.get("primitives", [])},
        }
    return out


@dataclass(frozen=True, slots=True)
class RunSeries:
    """What the figures and claims read back from a run log (at the log rate)."""

    t: np.ndarray  # (T,) s
    pos: dict[str, np.ndarray]  # frame -> (T, 3) m
    ref: dict[str, np.ndarray]  # frame -> (T, 3) m, NaN without a reference
    mask: np.ndarray  # (T,) bool, any interaction
    ttc_t: np.ndarray  # (K,) s
    ttc_w: np.ndarray  # (K, l) barycentric weights (empty without TTC)
    ttc_definition: np.ndarray  # (K,) object: active definition names

    def error(self, frame: str = "ee") -> np.ndarray:
        """(T,) ||x - x_d|| [m] of ``frame`` (NaN where no reference)."""
        return np.linalg.norm(self.pos[frame] - self.ref[frame], axis=1)


def read_series(log_path: Path, frames: Sequence[str] = ("ee", "elbow")) -> RunSeries:
    """Read a run log into a ``RunSeries``."""
    from kinteach.record import RunLog

    log = RunLog.open(log_path)
    pos, ref = {}, {}
    t = np.zeros(0)
    for f in frames:
        t, pos[f], ref[f] = log.frame_trajectory(f)
    tm, mm = log.interaction_mask()
    idx = np.searchsorted(tm, t, side="right") - 1
    mask = np.where(idx >= 0, mm[np.clip(idx, 0, None)] if len(mm) else False, False)
    ttc_t, ttc_w, ttc_d = np.zeros(0), np.zeros((0, 0)), np.zeros(0, dtype=object)
    if "/ttc" in log.topics():
        s = log.series("/ttc")
        ttc_t = np.asarray(s["t"], dtype=float) if "t" in s else np.zeros(0)
        ttc_w = np.asarray(s.get("weights", np.zeros((0, 0))), dtype=float)
        ttc_d = np.asarray(s.get("definition", np.zeros(0)), dtype=object)
    return RunSeries(t, pos, ref, mask.astype(bool), ttc_t, ttc_w, ttc_d)


def max_distance(a: np.ndarray, b: np.ndarray) -> float:
    """max_t ||a(t) - b(t)|| over the common samples of two (T, D) arrays."""
    n = min(len(a), len(b))
    return float(np.max(np.linalg.norm(a[:n] - b[:n], axis=1))) if n else 0.0


FOREARM_POINT = (0.0, 0.0, 0.2)
"""m, in link_4 (``elbow``): the end of link_4 (the A5 origin), where the estimator's contact
model ([Saveriano2015] IV-B: "the contact occurs at the end of the contact link") puts a touch
on the forearm, so the estimate reads the applied force. A push at the elbow frame's origin (A4)
lies on the A3 and A4 axes and is read as ~2x the force at the end of link_2."""


def joint_config_at(log_path: Path, t: float) -> np.ndarray:
    """(nq,) measured joint configuration [rad] in a run log nearest to time ``t`` [s]."""
    from kinteach.record import RunLog

    s = RunLog.open(log_path).series("/joint_state")
    k = int(np.argmin(np.abs(np.asarray(s["t"], dtype=float) - t)))
    return np.asarray(s["q"][k], dtype=float)


def selfmotion_direction(
    q: np.ndarray,
    *,
    frame: str = "elbow",
    point: Sequence[float] = FOREARM_POINT,
    ee: str = "ee",
    prefer: Sequence[float] = (0.0, 1.0, 0.0),
) -> tuple[np.ndarray, float]:
    """World direction (3,) in which a push at ``point`` of ``frame`` is compatible with the
    6-D end-effector task at ``q``, and the share of a unit push that is.

    The 7-DoF LWR with a 6-D EE task has one self-motion: ``n`` (nv,), the null-space basis of
    the EE Jacobian (its last right singular vector), swings the elbow about the shoulder-wrist
    axis. The point then moves along ``d = J_p(q) n`` (J_p its (3, nv) Jacobian): a push along
    ``d`` can be followed without moving the EE, to first order ([Saveriano2015] V-A.2: "T_ee
    and T_ic are not in conflict"). Returns ``(d / ||d||, sign chosen toward prefer)``, with the
    second value ``||d||`` [m/rad] (how far the point moves per rad of self-motion).
    """
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot(ROBOT)
    model, data = robot.pinocchio()
    q = np.asarray(q, dtype=float)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    J_ee = pin.getFrameJacobian(model, data, robot.frame_id(model, ee), lwa)  # (6, nv)
    n = np.linalg.svd(J_ee)[2][-1]  # (nv,) self-motion direction
    fid = robot.frame_id(model, frame)
    M = data.oMf[fid]
    r = M.rotation @ np.asarray(point, dtype=float)  # (3,) point - frame origin, world
    J = pin.getFrameJacobian(model, data, fid, lwa)  # (6, nv)
    J_p = J[:3] - pin.skew(r) @ J[3:]  # (3, nv)
    d = J_p @ n  # (3,)
    norm = float(np.linalg.norm(d))
    d = d / norm
    if float(d @ np.asarray(prefer, dtype=float)) < 0.0:
        d = -d
    return d, norm


def push_script(
    name: str,
    *,
    direction: Sequence[float] | np.ndarray,
    magnitude: float,
    start: float,
    stop: float,
    why: str,
    frame: str = "elbow",
    point: Sequence[float] = FOREARM_POINT,
    tremor: tuple[float, float] | None = None,
) -> str:
    """A teach script (TOML text) with one low-passed step force (``teach/forearm_push.toml``'s
    form); ``why`` becomes its comment header.

    ``tremor = (A, f)`` adds the fluctuation of a person's push: A [N] at f [Hz] along the same
    direction from ``start`` to ``stop`` + :data:`TREMOR_TAIL_S` (the hand lets go), written
    as alternating Hann pulses of half a period each (``profile = "pulse"``, unfiltered).
    """
    fmt = ", ".join
    comment = "".join(f"# {line}\n" for line in why.splitlines())
    text = (
        f"{comment}"
        f'name = "{name}"\n\n'
        "[[force]]\n"
        f'frame = "{frame}"\n'
        f"point = [{fmt(repr(float(v)) for v in point)}]   # m, in the frame\n"
        f"start = {start!r}                    # s\n"
        f"stop = {stop!r}                     # s\n"
        f"direction = [{fmt(repr(round(float(v), 6)) for v in direction)}]   # world frame\n"
        f"magnitude = {magnitude!r}               # N\n"
        'profile = "step"\n'
        "filter = { order = 2, cutoff_hz = 2.0 }\n"
    )
    if tremor is None:
        return text
    return text + _tremor_entries(frame, point, direction, tremor, start, stop + TREMOR_TAIL_S)


TREMOR_TAIL_S = 0.4
"""s: a person's push fluctuates on for this long after the step ends (the hand letting go)."""


def _tremor_entries(
    frame: str,
    point: Sequence[float],
    direction: Sequence[float] | np.ndarray,
    tremor: tuple[float, float],
    t0: float,
    t1: float,
) -> str:
    """``[[force]]`` pulses of alternating sign, A [N], half a period 1 / (2 f) [s] each."""
    A, f = tremor
    half = 0.5 / f  # s
    fmt = ", ".join
    out, k = [], 0
    while t0 + (k + 1) * half <= t1 + 1e-9:
        sign = 1.0 if k % 2 == 0 else -1.0
        out.append(
            "\n[[force]]   # tremor\n"
            f'frame = "{frame}"\n'
            f"point = [{fmt(repr(float(v)) for v in point)}]\n"
            f"start = {round(t0 + k * half, 6)!r}\n"
            f"stop = {round(t0 + (k + 1) * half, 6)!r}\n"
            f"direction = [{fmt(repr(round(sign * float(v), 6)) for v in direction)}]\n"
            f"magnitude = {float(A)!r}\n"
            'profile = "pulse"\n'
        )
        k += 1
    return "".join(out)


def deviation_from(a: RunSeries, b: RunSeries, frame: str, mask: np.ndarray) -> float:
    """max ||x_a(t) - x_b(t)|| [m] of ``frame`` over the samples of ``a`` where ``mask``: how far
    an interaction moved the frame from where the same run without it went."""
    n = min(len(a.t), len(b.t))
    m = mask[:n]
    if not m.any():
        return 0.0
    return float(np.max(np.linalg.norm(a.pos[frame][:n][m] - b.pos[frame][:n][m], axis=1)))


def no_chatter_claim(runs: str, switchings: Sequence[Any], control: Any, control_run: str) -> Any:
    """The claim of issue 14 item 5 for ``switchings`` (``chatter.Switching`` per taught run,
    described by ``runs``), with ``control`` the switching of ``control_run`` repeated with
    :data:`kinteach.experiments.chatter.RULE_OFF` (which must chatter)."""
    from kinteach.experiments.chatter import RULE_OFF_TEXT, statement
    from kinteach.experiments.report import claim

    return claim("no_chatter", statement(runs), "smooth switching (Table I; a person feels no "
                 "stiff/yielding alternation)", max(x.score for x in switchings), "", below=1.0,
                 control=(f"{RULE_OFF_TEXT}, {control_run}", control.score))  # fmt: skip


def switching_note(switchings: Sequence[Any], control: Any) -> str:
    """The notes' line on the switching of the taught runs and of the control."""
    from kinteach.experiments.chatter import RULE_OFF_TEXT

    return (
        "switching per taught run (transitions, weight reversals): "
        + ", ".join(f"({x.transitions}, {x.reversals})" for x in switchings)
        + f"; control ({RULE_OFF_TEXT}): ({control.transitions}, {control.reversals})"
    )

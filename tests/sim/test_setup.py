"""kinteach.sim.setup: default duration with TTC's wait-for-touch; controller options."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from kinteach.control.grasp import HOLD_S
from kinteach.errors import InputError
from kinteach.sim.config import SETTLE_S, RunConfig, load_controller_config
from kinteach.sim.setup import TOUCH_WAIT_S, default_duration

T = 10.0  # s, a primitive's generated duration


def _cfg(mode: str | None, controller: str = "ttc") -> RunConfig:
    opts = {} if mode is None else {"wait_for_touch": mode}
    return RunConfig(robot="lwr4", primitive="p.json", controller=controller,
                     controller_options=opts)  # fmt: skip


def _script(*stops: float | None):
    return SimpleNamespace(forces=[SimpleNamespace(stop=s) for s in stops], guides=[])


@pytest.mark.parametrize(
    ("mode", "stops", "expected"),
    [
        (None, (4.0,), T + SETTLE_S),
        ("start", (4.0, 2.0), 4.0 + HOLD_S + T + SETTLE_S),
        ("start", (None,), TOUCH_WAIT_S + HOLD_S + T + SETTLE_S),
        ("goal", (12.0,), 12.0 + HOLD_S + SETTLE_S),
        ("goal", (3.0,), T + HOLD_S + SETTLE_S),
    ],
)
def test_default_duration_allows_for_the_touch(mode, stops, expected) -> None:
    """The primitive + settling, plus the waiting time a touch needs (documented rule)."""
    driven = [SimpleNamespace(duration_s=T)]
    assert default_duration(_cfg(mode), driven, _script(*stops)) == pytest.approx(expected)


def test_controller_config_flags_win_and_bad_keys_name_the_file(tmp_path) -> None:
    """A TOML's keys are merged under the flags; an unknown key is an InputError naming key and
    file; options for a controller without any are refused."""
    p = tmp_path / "c.toml"
    p.write_text("f_i = 4.0\nf_s = 12.0\n")
    assert load_controller_config(p, "ttc", {"f_s": 20.0, "f_i": None}) == {"f_i": 4.0, "f_s": 20.0}
    p.write_text("fs = 4.0\n")
    with pytest.raises(InputError, match=r"c\.toml.*'fs'"):
        load_controller_config(p, "ttc")
    with pytest.raises(InputError, match="no such"):
        load_controller_config(tmp_path / "none.toml", "ttc")
    p.write_text("f_i = 4.0\n")
    with pytest.raises(InputError, match="takes no options"):
        load_controller_config(p, "impedance")


def test_smooth_primitives_are_run_as_generated_and_eq1_ones_smoothed():
    """Issue 12 item 5: a smooth-blend primitive's run reference is its generated mean as it is;
    an eq. 1 primitive's is smoothed (its switches step), so it differs from the raw mean."""
    import numpy as np

    from kinteach.demo.readers import read_demos
    from kinteach.hmm import generate
    from kinteach.primitive.ops import learn_primitive
    from kinteach.resources import data_dir
    from kinteach.sim.setup import _reference

    demos = read_demos(sorted((data_dir("demos") / "pick").glob("demo_0[0-4].csv")))
    for blend, differs in (("smooth", False), ("eq1", True)):
        prim, _ = learn_primitive(demos, n_states=7, time="raw", blend=blend)
        ref, _ = _reference(prim, 0.001)
        P, _, _ = ref.table
        mean = generate(prim.model, dt=0.001).mean
        gap = np.abs(P[: len(mean)] - mean[: len(P)]).max()
        assert (gap > 1e-3) if differs else (gap < 1e-9), (blend, gap)

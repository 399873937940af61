"""Tests for kinteach.gates: the --fail-if expression language."""

from __future__ import annotations

import pytest

from kinteach.errors import GateError, InputError
from kinteach.gates import check_gates, parse_gate

SUMMARY = {
    "status": "ok",
    "steps": 1000,
    "frames": {"ee": {"error_max_m": 0.002, "error_rms_m": 0.001, "final": [0.1, 0.2, 0.3]}},
    "interaction": [{"frame": "ee", "start": 1.0, "stop": 2.5, "force_max_n": 21.0}],
    "obstacles": {"post": {"min_clearance_m": 0.04, "collided": False}},
}


@pytest.mark.parametrize(
    ("expr", "expected"),
    [
        ("frames.ee.error_max_m > 0.003", False),
        ("frames.ee.error_max_m > 0.001", True),
        ("frames.ee.error_max_m>=0.002", True),
        ("steps == 1000", True),
        ("steps != 1000", False),
        ("frames.ee.final[2] < 0.31", True),
        ("frames.ee.final.2 < 0.29", False),
        ("interaction[0].force_max_n > 20 and obstacles.post.min_clearance_m < 0.05", True),
        ("steps < 10 or obstacles.post.collided == 1", False),
        ("steps < 10 or steps > 10 and steps < 5", False),  # and binds tighter than or
        ("(steps < 10 or steps > 10) and steps < 5000", True),
        ("obstacles.post.collided == 0", True),
        ("frames.ee.error_max_m < 1e-2", True),
    ],
)
def test_gate_truth_table(expr: str, expected: bool) -> None:
    """Each expression evaluates to the value worked out by hand on SUMMARY."""
    assert parse_gate(expr).evaluate(SUMMARY) is expected


def test_check_gates_raises_gate_error_naming_the_failing_gate() -> None:
    """A true expression is a failed gate: GateError (exit 4) quoting it; false ones pass."""
    gates = [parse_gate("steps < 10"), parse_gate("frames.ee.error_max_m > 0.001")]
    with pytest.raises(GateError, match="frames.ee.error_max_m > 0.001") as info:
        check_gates(gates, SUMMARY)
    assert info.value.exit_code == 4
    assert "steps < 10" not in str(info.value)
    check_gates([parse_gate("steps < 10")], SUMMARY)


@pytest.mark.parametrize(
    "expr",
    [
        "",
        "frames.ee.error_max_m >",
        "> 3",
        "steps 3",
        "steps < abc",
        "steps < 3 and",
        "__import__('os') == 1",
        "steps < 3)",
        "(steps < 3",
        "steps < 3; x",
    ],
)
def test_syntax_errors_are_input_errors(expr: str) -> None:
    """Malformed expressions (including code injection attempts) are InputError, never run."""
    with pytest.raises(InputError):
        parse_gate(expr).evaluate(SUMMARY)


def test_unknown_path_lists_available_keys() -> None:
    """A path missing from the summary is an InputError naming the keys at that level."""
    with pytest.raises(InputError, match="available: ee"):
        parse_gate("frames.hand.error_max_m > 1").evaluate(SUMMARY)
    with pytest.raises(InputError, match="not a number"):
        parse_gate("status == 1").evaluate(SUMMARY)

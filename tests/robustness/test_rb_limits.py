"""Limits: long demos, many states, many dims, constant and duplicated dims, eta at 0 and 1,
tiny (1e-6 m) and huge (1e4 m) coordinate scales. Each case runs in a fresh process
(``limits_probe.py``) and must work (or fail with an InputError naming the cause); CPU time and
peak memory are recorded (the numbers in docs/limits.md come from these runs)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import rb_helpers as rb

PROBE = Path(__file__).with_name("limits_probe.py")
FAST = ["const", "dup", "tiny", "huge", "eta0", "eta1", "20dims"]


def _probe(case: str) -> dict:
    res = subprocess.run(
        [sys.executable, str(PROBE), case], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def _check(case: str) -> dict:
    r = _probe(case)
    assert r["result"].startswith(("ok", "InputError")), r
    rb.record(
        "limits", case, f"{r['cpu_s']} s CPU, {r['peak_rss_mb']} MB peak RSS", r["result"][:120]
    )
    return r


@pytest.mark.parametrize("case", FAST)
def test_limit_cases(case: str) -> None:
    """Constant/duplicated dims, tiny/huge scales, eta 0/1 and 20 dims learn and generate."""
    r = _check(case)
    if case == "eta0":
        assert "max |mean change| 0" in r["result"]  # eta = 0 keeps the model exactly
    if case in ("tiny", "huge"):
        assert "converged True" in r["result"]


@pytest.mark.slow
def test_fifty_states() -> None:
    """50 states on 3 x 2000-sample demos learn in a few seconds."""
    assert _check("50states")["cpu_s"] < 30


@pytest.mark.fuzz_full
def test_hundred_thousand_samples() -> None:
    """A 100,000-sample demo learns (7 states) within a minute and ~200 MB."""
    r = _check("100k")
    assert r["cpu_s"] < 60 and r["peak_rss_mb"] < 400

"""Regression: primitive files with 1e400 (-> inf), deep nesting, huge integers or wrongly
typed name/frame/units/provenance gave ValueError, RecursionError, OverflowError or TypeError
tracebacks, or were accepted with a made-up value."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kinteach.errors import InputError
from kinteach.primitive import load_primitive
from kinteach.primitive.io import content_hash


def _rehashed(doc: dict) -> str:
    doc = dict(doc)
    doc["content_sha256"] = content_hash(doc)
    return json.dumps(doc)


CASES = {
    "1e400 literal": lambda text, doc: text.replace('"revision": 1', '"revision": 1e400'),
    "nested 100000 deep": lambda text, doc: "[" * 100000 + "]" * 100000,
    "huge integer in a model array": lambda text, doc: _rehashed(
        {**doc, "model": {**doc["model"], "initial": [10**400, 0]}}
    ),
    "provenance a list": lambda text, doc: _rehashed({**doc, "provenance": [1, 2]}),
    "name null": lambda text, doc: _rehashed({**doc, "name": None}),
    "frame an object": lambda text, doc: _rehashed({**doc, "frame": {"a": 1}}),
    "units a string": lambda text, doc: _rehashed({**doc, "units": "m"}),
}


@pytest.mark.parametrize("kind", sorted(CASES))
def test_bad_primitive_is_input_error(seeds, tmp_path: Path, kind: str) -> None:
    """Each malformed primitive is refused with one InputError line naming the file."""
    text = seeds["primitive"].read_text()
    p = tmp_path / "bad.json"
    p.write_text(CASES[kind](text, json.loads(text)))
    with pytest.raises(InputError) as e:
        load_primitive(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)

"""Versioned primitive JSON: bit-exact round trips, hashes, versions, golden files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.primitive import dump_primitive, load_primitive, save_primitive
from kinteach.primitive.io import SCHEMA_PATH, content_hash

GOLDEN = Path(__file__).parent.parent / "data" / "primitive_v1.0.json"


def test_roundtrip_is_bit_exact(tmp_path, prim):
    """Saving and loading gives the same float64 bits and the same file bytes again."""
    p = tmp_path / "p.json"
    sha = save_primitive(prim, p)
    back = load_primitive(p)
    assert back.content_sha256 == sha
    for name in ("initial", "transition", "weights", "means", "covariances"):
        a, b = getattr(prim.model, name), getattr(back.model, name)
        assert a.tobytes() == b.tobytes(), name
    assert dump_primitive(back) == p.read_bytes()


def test_same_inputs_same_bytes(prim):
    """Two dumps of equal primitives are byte-identical."""
    assert dump_primitive(prim) == dump_primitive(prim)


def test_hash_mismatch_is_refused(tmp_path, prim):
    """A file edited after writing (hash no longer matches) is refused with a clear error."""
    p = tmp_path / "p.json"
    save_primitive(prim, p)
    doc = json.loads(p.read_text())
    doc["name"] = "edited"
    p.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="content_sha256 does not match"):
        load_primitive(p)


def _rewrite(doc: dict, p: Path) -> None:
    doc["content_sha256"] = content_hash(doc)
    p.write_text(json.dumps(doc))


def test_versions(tmp_path, prim):
    """Any 1.x minor version loads; another major version is refused naming what is supported."""
    p = tmp_path / "p.json"
    save_primitive(prim, p)
    doc = json.loads(p.read_text())
    doc["format_version"] = "1.7"
    doc["new_key_from_the_future"] = {"a": 1}
    _rewrite(doc, p)
    assert load_primitive(p).name == "small"
    doc["format_version"] = "2.0"
    _rewrite(doc, p)
    with pytest.raises(InputError, match=r"format_version 2\.0 is not supported .*reads 1\.x"):
        load_primitive(p)


def test_golden_v1_keeps_loading():
    """The golden 1.0 file in tests/data loads with the values it was written with."""
    prim = load_primitive(GOLDEN)
    assert prim.dims == ("x", "y") and prim.revision == 1
    np.testing.assert_array_equal(prim.model.transition, [[0.99, 0.01], [0.0, 1.0]])
    assert prim.model.means[0, 0, 0] == 1.0 / 3.0


def test_output_is_never_overwritten_without_force(tmp_path, prim):
    """save_primitive refuses an existing file unless force=True."""
    p = tmp_path / "p.json"
    shutil.copy(GOLDEN, p)
    before = p.read_bytes()
    with pytest.raises(InputError, match="exists"):
        save_primitive(prim, p)
    assert p.read_bytes() == before


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(format="other"), "not a kinteach primitive"),
        (lambda d: d["model"].update(transition=[[0.5, 0.6], [0.0, 1.0]]), "rows must sum to 1"),
        (lambda d: d["model"].update(transition=[[0.5, 0.5], [0.5, 0.5]]), "left-to-right"),
        (lambda d: d["model"].update(means="x"), "model.means must be"),
        (lambda d: d.update(dims=["x"]), "dims"),
        (lambda d: d.pop("revision"), "'revision' is missing"),
        (lambda d: d.update(revision=0), "revision must be an integer >= 1"),
    ],
)
def test_malformed_documents(tmp_path, prim, mutate, message):
    """Malformed but correctly hashed documents are InputErrors naming the file and the key."""
    p = tmp_path / "p.json"
    save_primitive(prim, p)
    doc = json.loads(p.read_text())
    mutate(doc)
    _rewrite(doc, p)
    with pytest.raises(InputError, match=message) as e:
        load_primitive(p)
    assert str(p) in str(e.value)


def test_not_json(tmp_path):
    """Non-JSON and NaN-bearing files are refused."""
    p = tmp_path / "p.json"
    p.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_primitive(p)
    p.write_text('{"a": NaN}')
    with pytest.raises(InputError, match="not valid JSON"):
        load_primitive(p)


def test_shipped_schema_validates_written_files(tmp_path, prim):
    """Written files validate against the shipped JSON Schema (and a broken one does not)."""
    import jsonschema

    schema = json.loads(SCHEMA_PATH.read_text())
    doc = json.loads(dump_primitive(prim))
    jsonschema.validate(doc, schema)
    doc["format_version"] = "2.0"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema)

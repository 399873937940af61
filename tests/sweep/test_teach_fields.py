"""``kinteach.sweep.teach_fields``: setting a teach script's fields and writing it back."""

from __future__ import annotations

import pytest

from kinteach.errors import InputError
from kinteach.resources import data_dir
from kinteach.sweep.teach_fields import (
    dumps_toml,
    set_teach_fields,
    teach_document,
    teach_overridden_script,
)


def test_teach_toml_round_trips(tmp_path) -> None:
    """The teach-script writer gives back the same document (strings, lists, inline tables)."""
    import tomllib

    from kinteach.resources import data_dir

    for name in ("elbow_55N_step.toml", "a_goal_guide.toml", "new_goal.toml"):
        doc = teach_document(str(data_dir("teach") / name))
        assert tomllib.loads(dumps_toml(doc)) == doc


def test_set_fields_changes_a_copy_and_is_checked() -> None:
    """Setting a field changes that field of a copy only; a value the teach-script reader
    refuses is an InputError naming the field."""
    path = str(data_dir("teach") / "elbow_55N_step.toml")
    doc = teach_document(path)
    new = set_teach_fields(doc, {"teach.force.0.magnitude": 30.0})
    assert new["force"][0]["magnitude"] == 30.0 and doc["force"][0]["magnitude"] == 55.0
    assert "magnitude = 30.0" in teach_overridden_script(
        doc, {"teach.force.0.magnitude": 30.0}, path
    )
    with pytest.raises(InputError, match="magnitude"):
        teach_overridden_script(doc, {"teach.force.0.magnitude": -1.0}, path)

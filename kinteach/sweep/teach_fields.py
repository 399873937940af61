"""Teach-script fields a sweep varies (``teach.force.0.magnitude``): the script as a TOML
document, the fields set in a copy, checked by the teach-script reader, and written back as
TOML (the subset teach scripts use) into the task's folder, so each run's script is a file
``kinteach run --teach-script`` takes as it is.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from kinteach.errors import InputError


def teach_document(path: str) -> dict[str, Any]:
    """A teach script as its TOML document (for changing fields)."""
    from kinteach.teach.fields import read_toml

    return read_toml(path)


def set_teach_fields(doc: Mapping[str, Any], fields: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of teach document ``doc`` with ``teach.<force|guide>.<i>.<key>`` fields set."""
    out = copy.deepcopy(dict(doc))
    for key, value in fields.items():
        _, kind, i, name = key.split(".")
        entries = out.get(kind, [])
        if int(i) >= len(entries):
            raise InputError(f"{key}: the teach script has {len(entries)} [[{kind}]] entries")
        entries[int(i)][name] = value
    return out


def teach_overridden_script(doc: Mapping[str, Any], fields: Mapping[str, Any], path: Any) -> Any:
    """Validate ``doc`` with ``fields`` set, as the teach-script reader does; returns the
    TOML text of the changed script."""
    import tempfile

    from kinteach.teach import load_teach_script

    text = dumps_toml(set_teach_fields(doc, fields))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / Path(str(path)).name
        p.write_text(text, encoding="utf-8")
        try:
            load_teach_script(p)
        except InputError as e:
            raise InputError(str(e).split(": ", 1)[-1]) from None
    return text


def dumps_toml(doc: Mapping[str, Any]) -> str:
    """TOML text of a teach document: top-level scalars, then arrays of tables (the subset a
    teach script uses; nested tables become inline tables)."""
    lines = [f"{k} = {_value(v)}" for k, v in doc.items() if not _is_table_array(v)]
    for k, v in doc.items():
        if _is_table_array(v):
            for entry in v:
                lines += ["", f"[[{k}]]"] + [f"{kk} = {_value(vv)}" for kk, vv in entry.items()]
    return "\n".join(lines) + "\n"


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(e, dict) for e in v)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        if isinstance(v, float) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_value(e) for e in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_value(e)}" for k, e in v.items()) + " }"
    raise InputError(f"cannot write {v!r} into a teach script")

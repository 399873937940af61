"""Safety: no pickle, eval, exec, allow_pickle=True or yaml.load in the package source; the
teach-script and scene bounds hold just above their documented values."""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

import pytest
import rb_helpers as rb

from kinteach.errors import InputError

PACKAGE = Path(__file__).resolve().parents[2] / "kinteach"
# patterns over the code tokens joined by single spaces
FORBIDDEN = [
    r"\bpickle\b",
    r"(?<!\. )\beval \(",
    r"(?<!\. )\bexec \(",
    r"\ballow_pickle = True\b",
    r"\byaml \. load \(",
    r"\bmarshal\b",
    r"\bshelve\b",
    r"\b__import__ \(",
]


def _code_tokens(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every token that is code: comments and string literals (docstrings,
    messages such as "object arrays need pickle; refused") are dropped, so text that only
    mentions a forbidden name passes (the allow-list)."""
    toks = tokenize.generate_tokens(io.StringIO(path.read_text()).readline)
    skip = (tokenize.COMMENT, tokenize.STRING, tokenize.NL, tokenize.NEWLINE)
    return [(t.start[0], t.string) for t in toks if t.type not in skip]


def test_no_unsafe_deserialization_or_eval_in_source() -> None:
    """No module of kinteach uses pickle, eval/exec, allow_pickle=True, yaml.load, marshal,
    shelve or __import__ in code (comments and docstrings may mention them)."""
    hits = []
    files = sorted(PACKAGE.rglob("*.py"))
    for f in files:
        toks = _code_tokens(f)
        line_text: dict[int, str] = {}
        for ln, s in toks:
            line_text[ln] = line_text.get(ln, "") + " " + s
        for ln, text in line_text.items():
            for pat in FORBIDDEN:
                if re.search(pat, text):
                    hits.append(f"{f.relative_to(PACKAGE.parent)}:{ln}: {pat}")
    rb.record(
        "safety",
        "package source",
        "grep for pickle/eval/exec/allow_pickle=True/yaml.load",
        "none found" if not hits else "FOUND",
        len(files),
    )
    assert not hits, hits


def test_np_load_always_refuses_pickle() -> None:
    """Every np.load call in the package passes allow_pickle=False."""
    for f in sorted(PACKAGE.rglob("*.py")):
        for m in re.finditer(r"np\.load\(([^)]*)\)", f.read_text()):
            assert "allow_pickle=False" in m.group(1), f"{f}: {m.group(0)}"


GUIDE = '[[guide]]\nframe = "ee"\ntarget = [0.1, 0.2, 0.3]\nstiffness = {K}\nmax_force = {F}\n'
FORCE = '[[force]]\nframe = "ee"\ndirection = [0, 0, 1]\nmagnitude = {F}\npoint = [{P}, 0, 0]\n'
SCENE = '[[obstacle]]\nname = "b"\nshape = "box"\npos = [{P}, 0, 0]\nsize = [{S}, 0.1, 0.1]\n'


def _bound_cases():
    from kinteach.sim.scene import COORD_BOUND
    from kinteach.teach.script import FORCE_BOUND, POSITION_BOUND, STIFFNESS_BOUND

    def over(x: float) -> float:
        return x * (1 + 1e-9)

    ok = {"K": 300.0, "F": 40.0, "P": 0.0, "S": 0.1}
    return (
        [
            ("teach force magnitude", FORCE, "F", FORCE_BOUND, "magnitude"),
            ("teach force point", FORCE, "P", POSITION_BOUND, "point[0]"),
            ("teach guide stiffness", GUIDE, "K", STIFFNESS_BOUND, "stiffness"),
            ("teach guide max_force", GUIDE, "F", FORCE_BOUND, "max_force"),
            ("scene obstacle pos", SCENE, "P", COORD_BOUND, "pos[0]"),
            ("scene obstacle size", SCENE, "S", COORD_BOUND, "size[0]"),
        ],
        ok,
        over,
    )


@pytest.mark.parametrize("case", range(6))
def test_numeric_bounds_just_over(tmp_path: Path, case: int) -> None:
    """A value at the documented bound is accepted; one just above it (1 + 1e-9) is refused
    with an InputError naming the key."""
    from kinteach.sim.scene import load_scene
    from kinteach.teach import load_teach_script

    cases, ok, over = _bound_cases()
    name, template, var, bound, key = cases[case]
    reader = load_scene if name.startswith("scene") else load_teach_script
    p = tmp_path / "f.toml"
    for value, accepted in ((bound, True), (over(bound), False)):
        p.write_text(template.format(**{**ok, var: repr(value)}))
        if accepted:
            reader(p)
        else:
            with pytest.raises(InputError, match=re.escape(key)):
                reader(p)
    rb.record("safety", "numeric bounds", f"{name} at {bound:g} / just over", "accepted / refused")

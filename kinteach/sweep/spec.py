"""A sweep spec (TOML): the ``kinteach run`` options every task shares, the grid and random
draws that vary them, and an optional refinement of each run's log.

```toml
name = "push x f_s"
refine = { eta = [0.6] }          # optional, before the first table: refine each run's log
[base]                            # kinteach run options by long name; paths relative to here
robot = "lwr4"
primitive = "../primitives/pick.json"
controller = "ttc"
teach-script = "../teach/ee_push_20N.toml"
duration = 2.0
[grid]                            # the product of these lists, first key slowest
"teach.force.0.magnitude" = [10.0, 20.0, 30.0]   # a field of the teach script
f-s = [10.0, 15.0, 20.0]
[random]                          # optional: n draws per grid point, seeded
n = 4
seed = 0
"teach.force.0.start" = { uniform = [0.2, 0.8] }  # or loguniform, normal, integers, choice
[figure]
metric = "frames.ee.error_max_m"  # the summary figure's metric (default)
```

``load_sweep_spec`` checks all of it (an ``InputError`` naming the key, exit 2) without
running anything: option kinds, grid values merged into the base (controller options through
the controller's own validation), teach fields against the teach script.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from kinteach.errors import InputError
from kinteach.sweep.options import (
    REQUIRED,
    RUN_OPTIONS,
    check_value,
    resolve_path,
    resolve_robot,
)

TOP_KEYS = ("name", "description", "base", "grid", "random", "refine", "figure")
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")
TEACH_PREFIX = "teach."
DEFAULT_METRIC = "frames.ee.error_max_m"


@dataclass(frozen=True, slots=True)
class RandomAxis:
    """A parameter drawn from a named distribution: ``uniform``/``loguniform`` [low, high],
    ``normal`` [mean, std], ``integers`` [low, high] (inclusive), ``choice`` [values...]."""

    name: str
    distribution: str
    args: tuple[Any, ...]


@dataclass(frozen=True, slots=True)
class SweepSpec:
    """A checked sweep spec; paths in ``base`` and ``grid`` are absolute."""

    path: str
    name: str
    base: Mapping[str, Any]
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    random: tuple[RandomAxis, ...] = ()
    n_random: int = 0
    seed: int = 0
    refine_eta: tuple[float, ...] = ()
    metric: str = DEFAULT_METRIC

    def __post_init__(self) -> None:
        object.__setattr__(self, "base", MappingProxyType(dict(self.base)))

    @property
    def parameters(self) -> tuple[str, ...]:
        """The varied parameters, in column order: grid keys, then random ones."""
        return tuple(k for k, _ in self.grid) + tuple(a.name for a in self.random)

    @property
    def n_tasks(self) -> int:
        """Tasks of the sweep: the grid's product times the random draws (at least 1 each)."""
        n = math.prod(len(v) for _, v in self.grid)
        return n * max(1, self.n_random)


def _fail(path: Any, key: str, message: str) -> InputError:
    return InputError(f"{key}: {message}", path=path)


def _table(doc: Mapping[str, Any], key: str, path: Any) -> dict[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise _fail(path, key, f"must be a table, got {value!r}")
    return value


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep spec (see the module docstring)."""
    from kinteach.teach.fields import read_toml

    p = Path(path)
    doc = read_toml(p)
    for key in doc:
        if key not in TOP_KEYS:
            raise _fail(p, key, f"unknown key; allowed: {', '.join(TOP_KEYS)}")
    name = doc.get("name", p.stem)
    if not isinstance(name, str):
        raise _fail(p, "name", f"must be a string, got {name!r}")
    here = p.resolve().parent
    base = {k: _option(k, v, f"base.{k}", here, p) for k, v in _table(doc, "base", p).items()}
    grid_doc = _table(doc, "grid", p)
    grid = tuple((k, _axis(k, v, here, p)) for k, v in grid_doc.items())
    for key in REQUIRED:
        if key not in base and key not in grid_doc:
            raise _fail(p, f"base.{key}", "missing: a sweep needs robot, primitive and controller")
    random_axes, n_random, seed = _random(_table(doc, "random", p), p)
    names = [k for k, _ in grid] + [a.name for a in random_axes]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise _fail(p, dup, "is both in [grid] and [random]; give it in one place")
    for k in names:
        if k in base and not k.startswith(TEACH_PREFIX):
            raise _fail(p, k, "is set in [base] and varied too; drop it from [base]")
    spec = SweepSpec(
        path=str(p),
        name=name,
        base=base,
        grid=grid,
        random=random_axes,
        n_random=n_random,
        seed=seed,
        refine_eta=_refine(doc.get("refine"), p),
        metric=_metric(_table(doc, "figure", p), p),
    )
    _check_values(spec, p)
    return spec


def _option(key: str, value: Any, where: str, base_dir: Path, path: Any) -> Any:
    if key.startswith(TEACH_PREFIX):
        raise _fail(path, where, "teach-script fields are varied in [grid] or [random] only")
    if key not in RUN_OPTIONS:
        allowed = ", ".join(RUN_OPTIONS)
        raise _fail(path, where, f"unknown kinteach run option; allowed: {allowed}")
    value = check_value(key, value, where, path)
    kind = RUN_OPTIONS[key].kind
    if kind == "path":
        value = resolve_path(value, base_dir)
        if not Path(value).is_file():
            raise _fail(path, where, f"no such file {value}")
    if key == "robot":
        value = resolve_robot(value, base_dir)
    return value


def _axis(key: str, values: Any, base_dir: Path, path: Any) -> tuple[Any, ...]:
    where = f"grid.{key}"
    if not isinstance(values, list) or not values:
        raise _fail(path, where, f"must be a non-empty list of values, got {values!r}")
    if key.startswith(TEACH_PREFIX):
        _teach_key(key, where, path)
        return tuple(values)
    return tuple(_option(key, v, where, base_dir, path) for v in values)


def _teach_key(key: str, where: str, path: Any) -> tuple[str, int, str]:
    from kinteach.teach.script import FORCE_KEYS, GUIDE_KEYS

    parts = key.split(".")
    ok = len(parts) == 4 and parts[1] in ("force", "guide") and parts[2].isdigit()
    keys = FORCE_KEYS if ok and parts[1] == "force" else GUIDE_KEYS
    if not ok or parts[3] not in keys:
        raise _fail(
            path,
            where,
            "a teach-script field is teach.force.<i>.<key> or teach.guide.<i>.<key> "
            f"(force keys: {', '.join(FORCE_KEYS)}; guide keys: {', '.join(GUIDE_KEYS)})",
        )
    return parts[1], int(parts[2]), parts[3]


def _random(doc: dict[str, Any], path: Any) -> tuple[tuple[RandomAxis, ...], int, int]:
    if not doc:
        return (), 0, 0
    n, seed = doc.get("n"), doc.get("seed", 0)
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise _fail(path, "random.n", f"must be an integer >= 1 (draws per grid point), got {n!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _fail(path, "random.seed", f"must be an integer >= 0, got {seed!r}")
    axes = []
    for key, value in doc.items():
        if key in ("n", "seed"):
            continue
        where = f"random.{key}"
        if key.startswith(TEACH_PREFIX):
            _teach_key(key, where, path)
        elif key not in RUN_OPTIONS or RUN_OPTIONS[key].kind not in ("float", "int", "str"):
            raise _fail(path, where, "must be a teach field or a numeric/str kinteach run option")
        if not isinstance(value, dict) or len(value) != 1 or next(iter(value)) not in DISTRIBUTIONS:
            raise _fail(
                path, where, f"must be one distribution, e.g. {{uniform = [10.0, 20.0]}}; "
                f"allowed: {', '.join(DISTRIBUTIONS)}",
            )  # fmt: skip
        dist, args = next(iter(value.items()))
        axes.append(RandomAxis(key, dist, _dist_args(dist, args, f"{where}.{dist}", path)))
    if not axes:
        raise _fail(path, "random", "has n but no parameter to draw")
    return tuple(axes), n, seed


def _dist_args(dist: str, args: Any, where: str, path: Any) -> tuple[Any, ...]:
    if dist == "choice":
        if not isinstance(args, list) or not args:
            raise _fail(path, where, f"must be a non-empty list of values, got {args!r}")
        return tuple(args)
    nums = isinstance(args, list) and len(args) == 2
    nums = nums and all(isinstance(a, int | float) and not isinstance(a, bool) for a in args)
    nums = nums and all(math.isfinite(a) for a in args)
    if not nums:
        raise _fail(path, where, f"must be two finite numbers, got {args!r}")
    lo, hi = args
    if dist == "normal" and not hi > 0:
        raise _fail(path, where, f"std must be > 0, got {hi}")
    if dist in ("uniform", "integers") and not lo <= hi:
        raise _fail(path, where, f"needs low <= high, got {args}")
    if dist == "integers" and not all(isinstance(a, int) for a in args):
        raise _fail(path, where, f"must be two integers, got {args!r}")
    if dist == "loguniform" and not 0 < lo <= hi:
        raise _fail(path, where, f"needs 0 < low <= high, got {args}")
    return (lo, hi)


def _refine(value: Any, path: Any) -> tuple[float, ...]:
    if value is None:
        return ()
    if not isinstance(value, dict) or set(value) != {"eta"}:
        raise _fail(path, "refine", f"must be {{eta = [0.6, ...]}}, got {value!r}")
    etas = value["eta"]
    etas = etas if isinstance(etas, list) else [etas]
    for e in etas:
        if not (isinstance(e, int | float) and not isinstance(e, bool) and 0.0 <= e <= 1.0):
            raise _fail(path, "refine.eta", f"each eta must be a number in [0, 1], got {e!r}")
    if not etas or len(set(etas)) != len(etas):
        raise _fail(path, "refine.eta", f"must be a non-empty list of distinct values: {etas}")
    return tuple(float(e) for e in etas)


def _metric(doc: dict[str, Any], path: Any) -> str:
    for key in doc:
        if key != "metric":
            raise _fail(path, f"figure.{key}", "unknown key; allowed: metric")
    metric = doc.get("metric", DEFAULT_METRIC)
    if not isinstance(metric, str) or not metric:
        raise _fail(path, "figure.metric", f"must be a summary path string, got {metric!r}")
    return metric


def _check_values(spec: SweepSpec, path: Any) -> None:
    """Each grid value merged into the base must make a valid run configuration and teach
    script (the product itself is not enumerated: it may be huge)."""
    from kinteach.sweep.options import run_config
    from kinteach.sweep.teach_fields import teach_document, teach_overridden_script

    options = dict(spec.base)
    for key, values in spec.grid:
        if key in RUN_OPTIONS:
            options.setdefault(key, values[0])
    teach_axes = [(k, v) for k, v in spec.grid if k.startswith(TEACH_PREFIX)]
    teach_axes += [(a.name, None) for a in spec.random if a.name.startswith(TEACH_PREFIX)]
    script_path = options.get("teach-script")
    if teach_axes and script_path is None:
        raise _fail(
            path, teach_axes[0][0], "varies a teach-script field, but no teach-script is set"
        )
    if script_path is not None and teach_axes:
        doc = teach_document(script_path)
        for key, values in teach_axes:
            kind, i, _field = _teach_key(key, key, path)
            n = len(doc.get(kind, []))
            if i >= n:
                raise _fail(
                    path, key, f"the teach script has {n} [[{kind}]] entries ({script_path})"
                )
            for v in values or ():
                try:
                    teach_overridden_script(doc, {key: v}, script_path)
                except InputError as e:
                    raise _fail(path, f"grid.{key}", f"value {v!r}: {e}") from None
    for key, values in spec.grid:
        if key not in RUN_OPTIONS:
            continue
        for v in values:
            try:
                run_config({**options, key: v})
            except InputError as e:
                raise _fail(path, f"grid.{key}", f"value {v!r}: {e}") from None
    try:
        run_config(options)
    except InputError as e:
        raise _fail(path, "base", str(e)) from None

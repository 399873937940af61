"""A sweep's tasks: one ``kinteach run`` each, named by a hash of its inputs.

``iter_tasks(spec)`` yields them lazily in a fixed order (the grid's product, first key
slowest, then the random draws), so a grid of any size costs the memory of one task. Draw r
of a random axis comes from ``numpy.random.default_rng([seed, r])``: the same spec gives the
same values, whatever runs first.

A task's id is the SHA-256 (first 16 hex digits) of its inputs as canonical JSON: the resolved
options with every input file replaced by its content hash, the changed teach fields, the
refinement's etas and the kinteach version. Paths and the output folder are not in it, so a
spec moved elsewhere, or the same sweep into another folder, names its tasks the same.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from kinteach.sweep.options import RUN_OPTIONS
from kinteach.sweep.spec import TEACH_PREFIX, RandomAxis, SweepSpec

ID_HEX = 16  # hex digits of a task id: 64 bits, no collision in any sweep a cluster can run


@dataclass(frozen=True, slots=True)
class Task:
    """One run of a sweep: its place in the order, its id, and its varied parameters."""

    index: int
    id: str
    params: tuple[tuple[str, Any], ...]
    options: Mapping[str, Any]  # resolved kinteach run options (absolute paths)
    teach: Mapping[str, Any]  # teach-script field -> value
    refine_eta: tuple[float, ...]

    def payload(self, runs_dir: str) -> dict[str, Any]:
        """What a worker needs, as plain JSON-able data."""
        return {
            "index": self.index,
            "id": self.id,
            "params": [[k, v] for k, v in self.params],
            "options": dict(self.options),
            "teach": dict(self.teach),
            "refine_eta": list(self.refine_eta),
            "dir": str(Path(runs_dir) / self.id),
        }


def draw(axis: RandomAxis, seed: int, r: int, k: int) -> Any:
    """Draw r of random axis number k (an rng per draw and axis: order-independent)."""
    import numpy as np

    rng = np.random.default_rng([seed, r, k])
    lo_hi = axis.args
    if axis.distribution == "uniform":
        return float(rng.uniform(lo_hi[0], lo_hi[1]))
    if axis.distribution == "loguniform":
        return float(math.exp(rng.uniform(math.log(lo_hi[0]), math.log(lo_hi[1]))))
    if axis.distribution == "normal":
        return float(rng.normal(lo_hi[0], lo_hi[1]))
    if axis.distribution == "integers":
        return int(rng.integers(lo_hi[0], lo_hi[1], endpoint=True))
    return axis.args[int(rng.integers(len(axis.args)))]  # choice


def iter_tasks(spec: SweepSpec) -> Iterator[Task]:
    """The sweep's tasks in order (lazily; see the module docstring)."""
    from kinteach.version import __version__

    keys = [k for k, _ in spec.grid]
    draws = range(max(1, spec.n_random))
    index = 0
    for values in itertools.product(*(v for _, v in spec.grid)):
        for r in draws:
            params = list(zip(keys, values, strict=True))
            if spec.n_random:
                params += [(a.name, draw(a, spec.seed, r, k)) for k, a in enumerate(spec.random)]
            options = dict(spec.base)
            teach: dict[str, Any] = {}
            for k, v in params:
                (teach if k.startswith(TEACH_PREFIX) else options)[k] = v
            inputs = {
                "kinteach": __version__,
                "options": {k: _identity(k, v) for k, v in sorted(options.items())},
                "teach": dict(sorted(teach.items())),
                "refine_eta": list(spec.refine_eta),
            }
            text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), allow_nan=False)
            yield Task(
                index=index,
                id=_sha256(text.encode())[:ID_HEX],
                params=tuple(params),
                options=options,
                teach=teach,
                refine_eta=spec.refine_eta,
            )
            index += 1


def _identity(key: str, value: Any) -> Any:
    """An option as it enters the hash: a file by its content, anything else as itself."""
    if RUN_OPTIONS[key].kind == "path" or (key == "robot" and Path(value).is_absolute()):
        return {"sha256": file_sha256(value)}
    return value


@lru_cache(maxsize=256)
def file_sha256(path: str) -> str:
    p = Path(path)
    if p.is_dir():
        parts = [f"{q.relative_to(p)}:{file_sha256(str(q))}" for q in sorted(p.rglob("*"))
                 if q.is_file()]  # fmt: skip
        return _sha256("\n".join(parts).encode())
    from kinteach.fileio import sha256_file

    return sha256_file(p)


def _sha256(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()

"""Versioned JSON primitive files (docs/design.md 3.3).

Layout (required keys; more are written and tolerated)::

    {"format": "kinteach.primitive", "format_version": "1.0", "revision": 1,
     "parent_sha256": null, "content_sha256": "<hex>", "name": ..., "frame": "ee",
     "dims": ["x", "y", "z"], "units": ["m", "m", "m"],
     "model": {"initial": [N], "transition": [[N x N]], "means": [[N x (1+D)]],
               "covariances": [[[N x (1+D) x (1+D)]]], "sample_period_s": dt,
               "mixture": {"weights": [[N x M]], "means": [...], "covariances": [...]}},
     "provenance": {...}}

``means``/``covariances`` are the per-state Gaussians (moment-matched over the mixture when
M > 1, so tools that only know M = 1 still read a sensible model); ``mixture`` holds the M
components exactly and is present only when M > 1.

``content_sha256`` is the SHA-256 of the canonical JSON of the document without that key
(sorted keys, no spaces, UTF-8, no NaN). Floats are written with Python's shortest round-trip
repr, so a load-save cycle is bit-exact. Readers refuse an unknown major version and a file whose
hash does not match, and read every 1.x minor version.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.checks import is_finite_number
from kinteach.errors import InputError
from kinteach.fileio import atomic_write
from kinteach.hmm.model import HMM
from kinteach.limits import (
    MAX_PRIMITIVE_BYTES,
    check_primitive_counts,
    check_primitive_values,
    check_size,
)
from kinteach.primitive.types import Primitive

FORMAT = "kinteach.primitive"
FORMAT_VERSION = "1.1"
SUPPORTED_MAJOR = 1
SCHEMA_PATH = Path(__file__).with_name("primitive.schema.json")


def canonical_json(doc: Mapping[str, Any]) -> bytes:
    """The bytes hashed for ``content_sha256``."""
    return json.dumps(
        doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def content_hash(doc: Mapping[str, Any]) -> str:
    """SHA-256 hex of ``doc`` without its ``content_sha256`` key."""
    body = {k: v for k, v in doc.items() if k != "content_sha256"}
    return hashlib.sha256(canonical_json(body)).hexdigest()


def _tolist(a: np.ndarray) -> list:
    return np.asarray(a, dtype=float).tolist()


def primitive_to_doc(prim: Primitive) -> dict[str, Any]:
    """The JSON document of ``prim``, with ``content_sha256`` filled in."""
    m = prim.model
    mu, Sigma = m.state_gaussians()  # (N, 1+D), (N, 1+D, 1+D)
    model: dict[str, Any] = {
        "initial": _tolist(m.initial),
        "transition": _tolist(m.transition),
        "means": _tolist(mu),
        "covariances": _tolist(Sigma),
        "sample_period_s": float(m.dt),
        "n_gaussians": int(m.n_gaussians),
        "blend": m.blend,
    }
    if m.phase_means is not None and m.phase_covariances is not None:  # set together
        model["phase"] = {
            "means": _tolist(m.phase_means),
            "covariances": _tolist(m.phase_covariances),
        }
    if m.n_gaussians > 1:
        model["mixture"] = {
            "weights": _tolist(m.weights),
            "means": _tolist(m.means),
            "covariances": _tolist(m.covariances),
        }
    doc: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": prim.name,
        "revision": int(prim.revision),
        "parent_sha256": prim.parent_sha256,
        "frame": prim.frame,
        "dims": list(prim.dims),
        "units": list(prim.units),
        "model": model,
        "provenance": _plain(prim.provenance),
    }
    doc["content_sha256"] = content_hash(doc)
    return doc


def _plain(x: Any) -> Any:
    """Mappings/tuples/numpy values -> plain JSON types (for provenance)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


def dump_primitive(prim: Primitive) -> bytes:
    """The file bytes of ``prim``: sorted keys, one-space indent, trailing newline."""
    doc = primitive_to_doc(prim)
    text = json.dumps(doc, sort_keys=True, indent=1, ensure_ascii=False, allow_nan=False)
    return (text + "\n").encode("utf-8")


def save_primitive(prim: Primitive, path: str | os.PathLike[str], *, force: bool = False) -> str:
    """Write ``prim`` atomically to ``path``; return its ``content_sha256``."""
    data = dump_primitive(prim)
    atomic_write(path, data, force=force)
    return json.loads(data)["content_sha256"]


def load_primitive(path: str | os.PathLike[str]) -> Primitive:
    """Read a primitive file; InputError (naming the file) for anything malformed."""
    p = Path(path)
    check_size(p, MAX_PRIMITIVE_BYTES, "primitive file")
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise InputError("no such primitive file", path=p) from None
    except IsADirectoryError:
        raise InputError("is a folder, expected a primitive .json file", path=p) from None
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", path=p) from None
    check_primitive_counts(raw, str(p))
    try:
        doc = json.loads(
            raw.decode("utf-8"), parse_constant=_reject_constant, parse_float=_finite_float
        )
    except UnicodeDecodeError:
        raise InputError(
            "is not UTF-8 text; expected a kinteach primitive JSON file", path=p
        ) from None
    except (json.JSONDecodeError, ValueError) as e:
        raise InputError(f"is not valid JSON ({e})", path=p) from None
    except RecursionError:
        raise InputError("is not a primitive file (JSON nested too deeply)", path=p) from None
    return primitive_from_doc(doc, source=str(p))


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed in a primitive file")


def _finite_float(text: str) -> float:
    """A JSON number as a float; out-of-range ones (``1e400`` -> inf) are refused."""
    x = float(text)
    if x in (float("inf"), float("-inf")):
        raise ValueError(f"number {text[:30]} is out of the float range")
    return x


def _check_version(doc: Mapping[str, Any], source: str) -> None:
    if doc.get("format") != FORMAT:
        raise InputError(
            f"not a kinteach primitive (format is {doc.get('format')!r}, expected {FORMAT!r})",
            path=source,
        )
    version = doc.get("format_version")
    if not isinstance(version, str) or not version.count(".") == 1:
        raise InputError(
            f"format_version must be a string 'MAJOR.MINOR', got {version!r}", path=source
        )
    major, minor = version.split(".")
    if not (major.isdigit() and minor.isdigit()):
        raise InputError(f"format_version must be 'MAJOR.MINOR', got {version!r}", path=source)
    if int(major) != SUPPORTED_MAJOR:
        raise InputError(
            f"format_version {version} is not supported (this kinteach reads {SUPPORTED_MAJOR}.x); "
            "use a kinteach release that writes it",
            path=source,
        )


def _array(doc: Mapping[str, Any], key: str, ndim: int, source: str) -> np.ndarray:
    if key not in doc:
        raise InputError(f"model.{key} is missing", path=source)
    try:
        a = np.array(doc[key], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"model.{key} must be a {ndim}-D array of numbers", path=source) from None
    if a.ndim != ndim:
        raise InputError(f"model.{key} must be a {ndim}-D array, got {a.ndim}-D", path=source)
    if not np.all(np.isfinite(a)):
        raise InputError(f"model.{key} has non-finite values", path=source)
    return a


def _object(value: Any, what: str, source: str) -> dict:
    """``value`` if it is a JSON object, else an InputError naming ``what`` and ``source``."""
    if not isinstance(value, dict):
        raise InputError(f"{what} must be a JSON object", path=source)
    return value


def primitive_from_doc(doc: Any, *, source: str = "<memory>") -> Primitive:
    """Validate a parsed JSON document and build the Primitive (InputError names ``source``)."""
    doc = _object(doc, "top level", source)
    _check_version(doc, source)
    for key in ("revision", "dims", "model", "content_sha256"):
        if key not in doc:
            raise InputError(f"required key {key!r} is missing", path=source)
    expected = content_hash(doc)
    if doc["content_sha256"] != expected:
        raise InputError(
            "content_sha256 does not match the content (the file was edited or corrupted)",
            path=source,
        )
    dims = doc["dims"]
    if not isinstance(dims, list) or not dims or not all(isinstance(d, str) for d in dims):
        raise InputError("dims must be a non-empty list of strings", path=source)
    revision = doc["revision"]
    if not isinstance(revision, int) or isinstance(revision, bool) or revision < 1:
        raise InputError(f"revision must be an integer >= 1, got {revision!r}", path=source)
    parent = doc.get("parent_sha256")
    if parent is not None and not isinstance(parent, str):
        raise InputError("parent_sha256 must be a string or null", path=source)
    m = _object(doc["model"], "model", source)
    pi = _array(m, "initial", 1, source)
    A = _array(m, "transition", 2, source)
    if "mixture" in m:
        mix = _object(m["mixture"], "model.mixture", source)
        c = _array(mix, "weights", 2, source)
        mu = _array(mix, "means", 3, source)
        Sigma = _array(mix, "covariances", 4, source)
    else:
        c = np.ones((len(pi), 1))
        mu = _array(m, "means", 2, source)[:, None, :]
        Sigma = _array(m, "covariances", 3, source)[:, None, :, :]
    dt = m.get("sample_period_s", 0.01)
    if not is_finite_number(dt) or not dt > 0:
        raise InputError(
            f"model.sample_period_s must be a positive number, got {repr(dt)[:40]}", path=source
        )
    check_primitive_values(mu, Sigma, float(dt), source)
    # 1.0 files have no blend and were generated with eq. 1 as printed; they keep it
    blend = m.get("blend", "eq1")
    if blend not in ("smooth", "eq1"):
        raise InputError(
            f"model.blend must be 'smooth' or 'eq1', got {str(blend)[:40]!r}", path=source
        )
    phase_mu = phase_S = None
    if "phase" in m:
        ph = _object(m["phase"], "model.phase", source)
        phase_mu = _array(ph, "means", 3, source)
        phase_S = _array(ph, "covariances", 4, source)
    try:
        hmm = HMM(
            initial=pi,
            transition=A,
            weights=c,
            means=mu,
            covariances=Sigma,
            dt=float(dt),
            phase_means=phase_mu,
            phase_covariances=phase_S,
            blend=blend,
        )
    except ValueError as e:
        raise InputError(f"invalid model: {e}", path=source) from None
    units = doc.get("units") or []
    if not isinstance(units, list) or not all(isinstance(u, str) for u in units):
        raise InputError("units must be a list of strings", path=source)
    for key in ("name", "frame"):
        if key in doc and not isinstance(doc[key], str):
            raise InputError(f"{key} must be a string, got {type(doc[key]).__name__}", path=source)
    _object(doc.get("provenance") or {}, "provenance", source)
    try:
        return Primitive(
            model=hmm,
            dims=tuple(dims),
            frame=str(doc.get("frame", "ee")),
            units=tuple(units),
            name=str(doc.get("name", Path(source).stem)),
            revision=revision,
            parent_sha256=parent,
            provenance=doc.get("provenance") or {},
            content_sha256=doc["content_sha256"],
        )
    except ValueError as e:
        raise InputError(str(e), path=source) from None

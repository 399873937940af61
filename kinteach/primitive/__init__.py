"""Motion primitives as files: an HMM plus what it describes and where it came from.

A ``Primitive`` is an ``kinteach.hmm.HMM`` with the names and units of its spatial dims, the
robot frame they belong to, and its lineage (``revision``, ``parent_sha256``) and provenance
(sources and their hashes, states, gaussians, eta, window, seed). Files are versioned JSON
(docs/design.md 3.3); see ``kinteach.primitive.io``.
"""

from kinteach.primitive.io import (
    FORMAT,
    FORMAT_VERSION,
    dump_primitive,
    load_primitive,
    primitive_from_doc,
    primitive_to_doc,
    save_primitive,
)
from kinteach.primitive.types import Primitive

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "Primitive",
    "dump_primitive",
    "load_primitive",
    "primitive_from_doc",
    "primitive_to_doc",
    "save_primitive",
]

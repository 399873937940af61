"""The shipped primitive is what `kinteach learn` makes of the shipped demos."""

from __future__ import annotations

import numpy as np

from kinteach.demo.readers import read_demos
from kinteach.fileio import sha256_file
from kinteach.primitive import load_primitive
from kinteach.primitive.ops import learn_primitive
from kinteach.resources import data_dir

#: Re-learning may differ in the last bits where BLAS sums in another order on another CPU.
RELEARN_TOL = 1e-9


def test_shipped_pick_primitive_reproduces_from_the_shipped_demos():
    """primitives/pick.json: 7 states x 1 Gaussian from demos/pick/demo_00..04 (their hashes in
    its provenance), and learning them again gives the same parameters."""
    prim = load_primitive(data_dir("primitives") / "pick.json")
    files = sorted((data_dir("demos") / "pick").glob("demo_0[0-4].csv"))
    assert prim.model.n_states == 7 and prim.model.n_gaussians == 1
    assert [s["file"] for s in prim.provenance["sources"]] == [f.name for f in files]
    assert [s["sha256"] for s in prim.provenance["sources"]] == [sha256_file(f) for f in files]
    again, _ = learn_primitive(read_demos(files), n_states=7, name="pick")
    for name in ("transition", "means", "covariances"):
        np.testing.assert_allclose(
            getattr(again.model, name), getattr(prim.model, name), rtol=RELEARN_TOL, atol=1e-12
        )

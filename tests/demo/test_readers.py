"""Demonstration readers: good files load, every bad file gives one InputError naming it."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.demo.readers import read_demo, read_demos
from kinteach.errors import InputError


def _write(tmp_path, name: str, text: str):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_csv_with_comments_and_mask(tmp_path):
    """Comment lines are skipped, t becomes the time axis, 'interaction' becomes the mask."""
    p = _write(tmp_path, "d.csv", "# made by hand\n#\nt,x,y,interaction\n0,1,2,0\n0.1,1.5,2.5,1\n")
    d = read_demo(p)
    assert d.columns == ("x", "y")
    np.testing.assert_array_equal(d.t, [0.0, 0.1])
    np.testing.assert_array_equal(d.data, [[1, 2], [1.5, 2.5]])
    np.testing.assert_array_equal(d.mask, [False, True])


def test_column_selection_orders_columns(tmp_path):
    """--columns picks and orders data columns; a missing one lists what is available."""
    p = _write(tmp_path, "d.csv", "t,x,y,z\n0,1,2,3\n1,4,5,6\n")
    d = read_demo(p, ["z", "x"])
    np.testing.assert_array_equal(d.data, [[3, 1], [6, 4]])
    with pytest.raises(InputError, match=r"d\.csv: no column 'w'; available: x, y, z"):
        read_demo(p, ["w"])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x\n0,1\n0,2\n", "strictly increasing"),
        ("t,x\n0,1\n1,nan\n", "not finite"),
        ("t,x\n0,1\n1,inf\n", "not finite"),
        ("t,x\n0,1\n1,2,3\n", "line 3 has 3 cells"),
        ("t,x\n0,1\n1,abc\n", "line 3, column 'x': 'abc' is not a number"),
        ("x,y\n0,1\n1,2\n", "no 't' column"),
        ("t,x\n0,1\n", "at least 2"),
        ("# only comments\n", "no header"),
        ("t,x\n", "no data rows"),
        ("t,t\n0,1\n1,2\n", "appears twice"),
        ("t\n0\n1\n", "no data columns"),
        ("t,x,interaction\n0,1,0\n1,2,3\n", "only 0 and 1"),
    ],
)
def test_bad_csv(tmp_path, text, message):
    """Each malformed CSV raises InputError whose one-line message names the file."""
    p = _write(tmp_path, "bad.csv", text)
    with pytest.raises(InputError) as e:
        read_demo(p)
    assert message in str(e.value)
    assert str(e.value).startswith(str(p))
    assert "\n" not in str(e.value)


def test_demos_whose_columns_differ(tmp_path):
    """Demos learned together must share their columns; the error names the difference."""
    a = _write(tmp_path, "a.csv", "t,x,y\n0,1,2\n1,2,3\n")
    b = _write(tmp_path, "b.csv", "t,x,z\n0,1,2\n1,2,3\n")
    pattern = r"b\.csv: columns .* differ .*missing \['y'\], extra \['z'\]"
    with pytest.raises(InputError, match=pattern):
        read_demos([a, b])


def test_npz_roundtrip_and_errors(tmp_path):
    """NPZ demos load with allow_pickle=False; missing arrays and object arrays are refused."""
    p = tmp_path / "d.npz"
    np.savez(p, t=np.arange(3.0), data=np.ones((3, 2)), columns=np.array(["a", "b"]))
    d = read_demo(p)
    assert d.columns == ("a", "b") and d.data.shape == (3, 2)
    q = tmp_path / "e.npz"
    np.savez(q, t=np.arange(3.0), data=np.ones((3, 2)))
    with pytest.raises(InputError, match="has no array 'columns'"):
        read_demo(q)
    r = tmp_path / "f.npz"
    np.savez(r, t=np.arange(3.0), data=np.ones((3, 2)), columns=np.array(["a", None], dtype=object))
    with pytest.raises(InputError, match="pickle"):
        read_demo(r)
    s = tmp_path / "g.npz"
    s.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a readable .npz"):
        read_demo(s)


def test_unknown_suffix_and_missing_file(tmp_path):
    """Unknown formats and missing files are InputErrors naming the file."""
    with pytest.raises(InputError, match="allowed: .csv, .npz, .mcap"):
        read_demo(tmp_path / "x.txt")
    with pytest.raises(InputError, match="no such file"):
        read_demo(tmp_path / "x.csv")

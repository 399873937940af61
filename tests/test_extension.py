"""kinteach.extension: a compiled extension is used only with the C sources it was built from."""

from __future__ import annotations

import shutil
import sys
import warnings
from pathlib import Path

import pytest

from kinteach import extension, native

BUILT = sorted(Path(native.__file__).parent.glob("_kernels*.so"))
needs_build = pytest.mark.skipif(not BUILT, reason="no compiled C kernels in this install")


def copy_package(tmp_path: Path, name: str) -> Path:
    """The built extension and its C sources, copied into a package ``name`` under tmp_path."""
    pkg = tmp_path / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for p in Path(native.__file__).parent.glob("*.c"):
        shutil.copy(p, pkg / p.name)
    shutil.copy(BUILT[0], pkg / BUILT[0].name)
    return pkg


def test_sources_hash_changes_with_any_c_file(tmp_path: Path) -> None:
    """Names and contents both count; no sources gives None."""
    assert extension.sources_sha256(tmp_path) is None
    (tmp_path / "a.c").write_text("int a;")
    h1 = extension.sources_sha256(tmp_path)
    (tmp_path / "b.h").write_text("")
    h2 = extension.sources_sha256(tmp_path)
    (tmp_path / "a.c").write_text("int a; ")
    h3 = extension.sources_sha256(tmp_path)
    assert len({h1, h2, h3}) == 3


@needs_build
def test_the_build_embeds_the_hash_of_its_sources() -> None:
    """The installed extension carries the hash of the C files beside it (not stale)."""
    so = BUILT[0]
    assert extension.embedded_sha256(so) == extension.sources_sha256(so.parent)
    assert extension.staleness(so) is None
    assert native.status() in ("native", "off")


@needs_build
def test_a_stale_extension_is_refused_with_a_warning(tmp_path: Path) -> None:
    """An edited C source makes the extension stale: refuse_stale warns and says True; the
    fresh copy is accepted; a library without a hash is stale too."""
    pkg = copy_package(tmp_path, "fresh_pkg")
    sys.path.insert(0, str(tmp_path))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert not extension.refuse_stale("fresh_pkg._kernels")
        with (pkg / "_kernels.c").open("a") as f:
            f.write("\n/* edited after the build */\n")
        assert (
            extension.staleness(pkg / BUILT[0].name) == "the C sources changed after it was built"
        )
        with pytest.warns(extension.StaleExtensionWarning, match="python hatch_build.py"):
            assert extension.refuse_stale("fresh_pkg._kernels")
    finally:
        sys.path.remove(str(tmp_path))
    blank = tmp_path / "blank"
    blank.mkdir()
    (blank / "x.c").write_text("")
    (blank / "lib.so").write_bytes(b"\x7fELF" + b"\0" * 100)
    assert "no sources hash" in extension.staleness(blank / "lib.so")


def test_a_missing_module_is_not_stale() -> None:
    assert not extension.refuse_stale("kinteach.native._no_such_extension")

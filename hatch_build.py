"""Build hook: compile ``kinteach/native/_kernels.c`` (the loop's per-step laws in C).

Hatchling runs this for every wheel, editable ones included. The extension is optional: without
a C compiler the build warns on stderr and ships a pure-Python wheel, and ``kinteach.native``
falls back to the numpy laws (same results to 1e-12, ~10 us more per 1 ms step).

The compiled module is written beside its source (``kinteach/native/_kernels<EXT_SUFFIX>``,
git-ignored), where both an editable install and a test run from the checkout import it, and is
put into a regular wheel from there. Flags: ``-O2 -ffp-contract=off`` (no fused multiply-adds, so
results do not depend on the CPU's FMA support), C99, no ``-march``: the wheel runs on any x86-64.

Run ``python hatch_build.py`` to rebuild it in a checkout by hand.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import sysconfig
from pathlib import Path

SOURCE = Path("kinteach") / "native" / "_kernels.c"
CFLAGS = ["-O2", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-strict-aliasing"]


def compile_kernels(root: Path) -> Path | None:
    """Compile the extension in place under ``root``; its path, or None (with a warning)."""
    src = root / SOURCE
    out = src.with_name("_kernels" + sysconfig.get_config_var("EXT_SUFFIX"))
    cc = shlex.split(os.environ.get("CC", "cc"))
    include = sysconfig.get_paths()["include"]
    tmp = out.with_name(out.name + ".tmp")
    cmd = [*cc, *CFLAGS, f"-I{include}", str(src), "-o", str(tmp), "-lm"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as e:
        print(f"kinteach: no C kernels ({e}); the numpy laws will be used", file=sys.stderr)
        return None
    if res.returncode != 0:
        tmp.unlink(missing_ok=True)
        print(
            f"kinteach: compiling {SOURCE} failed; the numpy laws will be used\n{res.stderr}",
            file=sys.stderr,
        )
        return None
    os.replace(tmp, out)
    return out


try:
    from hatchling.builders.hooks.plugin.interface import BuildHookInterface
except ImportError:  # run by hand outside a build
    BuildHookInterface = object  # type: ignore[misc,assignment]


class NativeKernelsHook(BuildHookInterface):  # type: ignore[misc]
    """Compile the C kernels into the wheel (a platform wheel when they build)."""

    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict) -> None:
        if self.target_name != "wheel":
            return
        out = compile_kernels(Path(self.root))
        if out is None:
            return
        build_data["pure_python"] = False
        build_data["infer_tag"] = True
        if version != "editable":
            build_data["force_include"][str(out)] = f"kinteach/native/{out.name}"


if __name__ == "__main__":
    built = compile_kernels(Path(__file__).resolve().parent)
    print(built if built else "not built")
    sys.exit(0 if built else 1)

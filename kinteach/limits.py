"""Input limits, enforced when a file is read (docs/limits.md lists them with their reasons).

Every input kind has a size limit checked before it is parsed, so an oversize file is refused
within a second and without loading it: a text file is scanned in blocks (vectorized newline
search, never Python per byte) for its size, its longest line and its line count; an NPZ's
arrays are sized from their zip and ``.npy`` headers. What parsing yields is then bounded too:
samples per demo, dims, states, teach-script entries, and the ranges of a primitive's values
(time means against the generated duration, sample period, mean and covariance magnitudes).

Each refusal is an ``InputError`` (exit 2) of one line naming the file and the limit; a
message quotes at most ``EXCERPT_CHARS`` characters of the input.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from kinteach.errors import InputError

# demonstrations (CSV, NPZ, run logs)
MAX_DEMO_SAMPLES = 500_000  # samples per demo (100,000 learn in ~23 s, docs/limits.md)
MAX_DIMS = 64  # data columns of a demo, dims of a primitive
MAX_LINE_BYTES = 64 << 10  # one CSV line (64 dims of 17-digit numbers need ~1.2 kB)
MAX_GAP_STEPS = 100  # largest time step of a demo, in median steps
MAX_CSV_BYTES = 256 << 20  # a CSV demo file (500,000 rows of 64 dims fit)
# primitives
MAX_PRIMITIVE_BYTES = 64 << 20  # a primitive JSON file (200 states x 65 x 65 covariances fit)
MAX_STATES = 200  # as ``learn --states`` (kinteach.primitive.ops.MAX_STATES)
MAX_TIME_S = 1e5  # time means and the generated duration, s (as the longest run)
MAX_GENERATED_SAMPLES = 2_000_000  # generated duration / sample period
SAMPLE_PERIOD_S = (1e-4, 1.0)  # a primitive's sample period, s
MAX_ABS_MEAN = 1e6  # spatial means, in the dims' units (1000 km)
MAX_ABS_COVARIANCE = 1e12  # covariance entries, in the squared units
# teach scripts, scenes and other TOML
MAX_TOML_BYTES = 1 << 20  # a teach script or scene file
MAX_TEACH_ENTRIES = 1000  # [[force]] + [[guide]] tables of one teach script
MAX_SYNTH_DEMOS = 1000  # ``demos synth --count``
EXCERPT_CHARS = 40  # longest quote of an input in a message
BLOCK_BYTES = 1 << 20  # the scan's read size


def excerpt(text: str) -> str:
    """``text`` quoted for a message, cut to ``EXCERPT_CHARS``."""
    return repr(text if len(text) <= EXCERPT_CHARS else text[: EXCERPT_CHARS - 3] + "...")


def check_regular(path: str | os.PathLike[str], what: str) -> None:
    """Refuse a path that exists but is not a regular file or a folder (a FIFO would block
    the read forever, a device would stream without end)."""
    check_size(path, 1 << 62, what)


def check_size(path: str | os.PathLike[str], max_bytes: int, what: str) -> int:
    """The size of ``path``; InputError when above ``max_bytes`` (a FIFO or device: refused,
    it has no size to check)."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError:
        return 0  # the reader reports the missing file in its own words
    import stat

    if not stat.S_ISREG(st.st_mode) and not stat.S_ISDIR(st.st_mode):
        raise InputError(f"is not a regular file; a {what} must be one", path=p)
    if st.st_size > max_bytes:
        raise InputError(
            f"is {st.st_size} bytes; a {what} may have at most {max_bytes} (docs/limits.md)",
            path=p,
        )
    return st.st_size


def check_text_file(
    path: str | os.PathLike[str],
    what: str,
    *,
    max_bytes: int,
    max_line_bytes: int,
    max_lines: int | None = None,
) -> None:
    """Refuse a text file above ``max_bytes``, with a line above ``max_line_bytes`` or more
    than ``max_lines`` lines, reading it in blocks with numpy's vectorized newline search."""
    import numpy as np

    p = Path(path)
    if check_size(p, max_bytes, what) == 0:
        return
    line_len, line_no = 0, 1  # bytes of the open line so far, its number
    with open(p, "rb") as f:
        while block := f.read(BLOCK_BYTES):
            nl = np.flatnonzero(np.frombuffer(block, dtype=np.uint8) == 10)  # (k,)
            if nl.size:
                lens = np.diff(np.r_[-1, nl]) - 1  # (k,) the lines that end in this block
                lens[0] += line_len
                if lens.max() > max_line_bytes:
                    _long_line(
                        p, what, line_no + int(np.argmax(lens > max_line_bytes)), max_line_bytes
                    )
                line_no += int(nl.size)
                line_len = len(block) - int(nl[-1]) - 1
            else:
                line_len += len(block)
            if line_len > max_line_bytes:
                _long_line(p, what, line_no, max_line_bytes)
            if max_lines is not None and line_no - 1 > max_lines:
                raise InputError(
                    f"has more than {max_lines} lines; a {what} may have at most {max_lines} "
                    "(docs/limits.md)",
                    path=p,
                )


def _long_line(p: Path, what: str, line_no: int, limit: int) -> None:
    raise InputError(
        f"line {line_no} is longer than {limit} bytes; a {what} line may not be (docs/limits.md)",
        path=p,
    )


def check_time_gaps(t: Any, path: object) -> None:
    """Refuse a demo whose time ``t`` (T,) s jumps by more than ``MAX_GAP_STEPS`` median
    steps (a recording paused or two recordings joined): learning from it divides by empty
    states' weights (NaN) far from the file that caused it."""
    import numpy as np

    dt = np.diff(np.asarray(t, dtype=float))  # (T-1,)
    if dt.size < 2:
        return
    step = float(np.median(dt))
    i = int(np.argmax(dt))
    if step > 0 and dt[i] > MAX_GAP_STEPS * step:
        raise InputError(
            f"t jumps by {dt[i]:.4g} s after sample {i} (t={float(t[i]):.4g} s), "
            f"{dt[i] / step:.0f} times the median step {step:.4g} s; a demo must be one "
            f"evenly sampled recording (gaps up to {MAX_GAP_STEPS} steps): split or resample it",
            path=path,
        )


def check_count(n: int, limit: int, what: str, path: object) -> None:
    """InputError when ``n`` (of ``what``) exceeds ``limit``."""
    if n > limit:
        raise InputError(f"has {n} {what}; at most {limit} are read (docs/limits.md)", path=path)


def check_npz_members(path: str | os.PathLike[str]) -> None:
    """Refuse an NPZ whose arrays, by their zip and ``.npy`` headers, hold more than a demo
    may (``MAX_DEMO_SAMPLES`` x ``MAX_DIMS`` float64), before any array is loaded."""
    import zipfile

    import numpy as np

    p = Path(path)
    max_bytes = 8 * MAX_DEMO_SAMPLES * (MAX_DIMS + 1) + (1 << 16)
    try:
        with zipfile.ZipFile(p) as z:
            for info in z.infolist():
                if info.file_size > max_bytes:
                    raise InputError(
                        f"array {excerpt(info.filename)} unpacks to {info.file_size} bytes; at "
                        f"most {max_bytes} are read (docs/limits.md)",
                        path=p,
                    )
                if not info.filename.endswith(".npy"):
                    continue
                with z.open(info) as f:
                    fmt = np.lib.format
                    major, _minor = fmt.read_magic(f)
                    read = fmt.read_array_header_1_0 if major == 1 else fmt.read_array_header_2_0
                    shape, _, _ = read(f)
                if shape and shape[0] > MAX_DEMO_SAMPLES:
                    raise InputError(
                        f"array {excerpt(info.filename)} has {shape[0]} rows; a demo may have "
                        f"at most {MAX_DEMO_SAMPLES} samples (docs/limits.md)",
                        path=p,
                    )
    except (zipfile.BadZipFile, ValueError, OSError, EOFError):
        return  # the reader reports a malformed archive in its own words


def check_primitive_counts(raw: bytes, source: str) -> None:
    """Count a primitive file's states from its raw bytes before it is parsed (a JSON parse
    of a 1500-state file takes about a second, its strict checks and hash several): the one
    ``"initial": [...]`` key's flat list, found and counted by C-speed byte searches. More
    than ``MAX_STATES`` is refused at once. When the key is absent, repeated or not a flat
    list, nothing is decided here (the strict reader still checks the count)."""
    import re

    keys = [m.end() for m in re.finditer(rb'"initial"\s*:\s*\[', raw)]
    if len(keys) != 1:
        return
    end = raw.find(b"]", keys[0])
    if end < 0 or raw.find(b"[", keys[0], end) >= 0:
        return
    body = raw[keys[0] : end]
    n = body.count(b",") + 1 if body.strip() else 0
    check_count(n, MAX_STATES, "states", source)


def check_primitive_values(means: Any, covariances: Any, dt: float, source: str) -> None:
    """Bound a primitive's values before it is built (module docstring).

    Args:
        means: (N, M, 1+D) time first, then the dims.
        covariances: (N, M, 1+D, 1+D).
        dt: the sample period, s.
    """
    import numpy as np

    mu = np.asarray(means, dtype=float)  # (N, M, 1+D)
    Sigma = np.asarray(covariances, dtype=float)  # (N, M, 1+D, 1+D)
    N = mu.shape[0] if mu.ndim >= 1 else 0
    check_count(N, MAX_STATES, "states", source)
    if mu.ndim == 3:
        check_count(mu.shape[2] - 1, MAX_DIMS, "dims", source)
    lo, hi = SAMPLE_PERIOD_S
    if not (math.isfinite(dt) and lo <= dt <= hi):
        raise InputError(
            f"model.sample_period_s must be in [{lo:g}, {hi:g}] s, got {dt!r}"[:120], path=source
        )
    if mu.ndim != 3 or Sigma.ndim != 4 or mu.size == 0:
        return  # the model's own checks report the shapes
    t = mu[..., 0]  # (N, M) s
    if not np.all(np.abs(t) <= MAX_TIME_S):
        raise InputError(
            f"model time means must lie within +-{MAX_TIME_S:g} s, got up to "
            f"{float(np.max(np.abs(t))):.3g}",
            path=source,
        )
    s = mu[..., 1:]
    if s.size and not np.all(np.abs(s) <= MAX_ABS_MEAN):
        raise InputError(
            f"model means must lie within +-{MAX_ABS_MEAN:g} (the dims' units), got up to "
            f"{float(np.max(np.abs(s))):.3g}",
            path=source,
        )
    if not np.all(np.abs(Sigma) <= MAX_ABS_COVARIANCE):
        raise InputError(
            f"model covariance entries must lie within +-{MAX_ABS_COVARIANCE:g}, got up to "
            f"{float(np.max(np.abs(Sigma))):.3g}",
            path=source,
        )
    check_generated_samples(mu, Sigma, dt, source, what="the sample period")


def check_generated_samples(
    means: Any, covariances: Any, dt: float, source: object, *, what: str = "--dt"
) -> None:
    """Refuse a generation of more than ``MAX_GENERATED_SAMPLES`` samples: the duration is
    bounded by the last time mean plus 3 time standard deviations, sampled every ``dt`` s
    (``what`` names where ``dt`` came from)."""
    import numpy as np

    mu = np.asarray(means, dtype=float)  # (N, M, 1+D)
    Sigma = np.asarray(covariances, dtype=float)  # (N, M, 1+D, 1+D)
    if mu.ndim != 3 or Sigma.ndim != 4 or mu.size == 0:
        return
    T = float(np.max(mu[..., 0]) + 3.0 * math.sqrt(max(float(np.max(Sigma[..., 0, 0])), 0.0)))
    if T / dt > MAX_GENERATED_SAMPLES:
        raise InputError(
            f"generates about {T:.3g} s at {what} {dt:g} s = {T / dt:.3g} samples; at most "
            f"{MAX_GENERATED_SAMPLES} (docs/limits.md)",
            path=source,
        )

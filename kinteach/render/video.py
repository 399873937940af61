"""Writing frames: a video (``.mp4`` through imageio's ffmpeg plugin, ``.gif`` through its
pillow plugin) streamed frame by frame, or a strip of snapshots (``.png``) like the papers'
figures (seed 000 Fig. 7-8): frames side by side, each labelled with its sim time.

Files are written to a temporary name beside the target (same extension, so the writer picks
the format) and moved into place at the end: an interrupted render leaves nothing.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from kinteach.errors import InputError

VIDEO_EXTENSIONS = (".mp4", ".gif")
LABEL_PX = 28  # height of a snapshot's time label band [px]


@contextlib.contextmanager
def _atomic_path(path: Path, force: bool):
    from kinteach.fileio import check_output_path

    check_output_path(path, force=force)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float, *, force: bool) -> int:
    """Stream ``frames`` into a video at ``fps``; returns the number of frames written."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in VIDEO_EXTENSIONS:
        raise InputError(f"a video is {' or '.join(VIDEO_EXTENSIONS)}", path=p)
    try:
        import imageio.v2 as imageio  # pyright: ignore[reportMissingImports]  (the render extra)
    except ImportError:
        raise InputError("video output needs imageio: pip install 'kinteach[render]'") from None
    n = 0
    with _atomic_path(p, force) as tmp:
        if ext == ".mp4":
            kw = {"fps": fps, "codec": "libx264", "pixelformat": "yuv420p", "macro_block_size": 8,
                  "ffmpeg_log_level": "error", "output_params": ["-threads", "1"]}  # fmt: skip
        else:
            kw = {"duration": 1000.0 / fps, "loop": 0}
        try:
            writer = imageio.get_writer(tmp, format="FFMPEG" if ext == ".mp4" else "GIF", **kw)
        except (ImportError, RuntimeError, ValueError) as e:
            raise InputError(f"cannot write {ext}: {e} (pip install 'kinteach[render]')") from None
        with writer:
            for frame in frames:
                writer.append_data(frame)
                n += 1
    return n


def snapshot_strip(frames: Sequence[np.ndarray], times: Sequence[float]) -> np.ndarray:
    """(H + LABEL_PX, sum W, 3) uint8: the frames side by side, each labelled ``t = ... s``."""
    from PIL import Image, ImageDraw

    tiles = []
    for f, t in zip(frames, times, strict=True):
        img = Image.new("RGB", (f.shape[1], f.shape[0] + LABEL_PX), "white")
        img.paste(Image.fromarray(f), (0, LABEL_PX))
        ImageDraw.Draw(img).text((8, 6), f"t = {t:.2f} s", fill=(0, 0, 0))
        tiles.append(np.asarray(img))
        tiles.append(np.full((f.shape[0] + LABEL_PX, 4, 3), 255, np.uint8))  # a gap
    return np.hstack(tiles[:-1])


def write_png(path: str | Path, image: np.ndarray, *, force: bool) -> None:
    """``image`` as a PNG (no time stamps in it: same image, same bytes)."""
    from PIL import Image

    p = Path(path)
    with _atomic_path(p, force) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")

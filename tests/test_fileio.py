"""Atomic output: all or nothing, no overwrite without force."""

from __future__ import annotations

import pytest

from kinteach.errors import InputError
from kinteach.fileio import atomic_output, atomic_write


def test_atomic_write_refuses_overwrite(tmp_path):
    """An existing file is kept unless force is given."""
    p = tmp_path / "out.txt"
    atomic_write(p, "one", force=False)
    with pytest.raises(InputError, match="exists; pass --force"):
        atomic_write(p, "two", force=False)
    assert p.read_text() == "one"
    atomic_write(p, "two", force=True)
    assert p.read_text() == "two"


def test_interrupted_write_leaves_nothing(tmp_path):
    """An exception (or Ctrl-C) inside the block leaves neither the output nor a temp file."""
    p = tmp_path / "out.bin"
    with pytest.raises(KeyboardInterrupt), atomic_output(p, force=False) as f:
        f.write(b"half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_missing_folder(tmp_path):
    """Writing into a folder that does not exist is a clear InputError."""
    with pytest.raises(InputError, match="does not exist"):
        atomic_write(tmp_path / "nope" / "out.txt", "x", force=False)


# ---- special files, races and leftovers (issue 13, items 1, 2 and 7) ------------------------
import multiprocessing as mp  # noqa: E402
import os  # noqa: E402
import stat  # noqa: E402

from kinteach.fileio import clean_stale_temps, commit_temp, make_temp  # noqa: E402

RACE_WRITERS = 16  # concurrent writers per round
RACE_ROUNDS = 20  # the old check-then-rename lost about 1 round in 8


def _race_writer(path: str, k: int, start, results) -> None:
    start.wait()
    try:
        atomic_write(path, f"writer {k}\n" * 1000, force=False)
        results.put((k, "won"))
    except InputError as e:
        results.put((k, str(e)))


def test_many_concurrent_writers_without_force_exactly_one_wins(tmp_path):
    """Of 16 processes writing one target at the same instant without force, exactly one
    succeeds and the file holds its bytes (20 rounds); the others get 'exists'; no temp left."""
    ctx = mp.get_context("fork")
    for r in range(RACE_ROUNDS):
        path = str(tmp_path / f"race{r}.json")
        start, results = ctx.Barrier(RACE_WRITERS), ctx.Queue()
        procs = [
            ctx.Process(target=_race_writer, args=(path, k, start, results))
            for k in range(RACE_WRITERS)
        ]
        for p in procs:
            p.start()
        outcome = dict(results.get(timeout=60) for _ in procs)
        for p in procs:
            p.join(60)
        winners = [k for k, v in outcome.items() if v == "won"]
        assert len(winners) == 1, outcome
        assert all("exists; pass --force" in v for v in outcome.values() if v != "won")
        with open(path) as f:
            assert f.read() == f"writer {winners[0]}\n" * 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"race{r}.json" for r in range(RACE_ROUNDS)
    )


def test_force_never_replaces_a_fifo(tmp_path):
    """A FIFO at the target is refused with and without force and stays a FIFO; the refusal
    does not block (no reader is needed) and leaves no temp file."""
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    for force in (False, True):
        with pytest.raises(InputError, match="FIFO"):
            atomic_write(fifo, "x", force=force)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["pipe.json"]


def test_force_never_replaces_a_device_node(tmp_path):
    """A character device made with mknod in a temp folder (skipped only where the OS forbids
    mknod) is refused with force and is still the same device afterwards."""
    dev = tmp_path / "null"
    try:
        os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("mknod not permitted here")
    with pytest.raises(InputError, match="character device"):
        atomic_write(dev, "x", force=True)
    st = os.lstat(dev)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3)


def test_force_never_replaces_a_symlink_to_a_device(tmp_path):
    """A symlink to a device (as /dev/stdout is) is refused with force and stays a symlink."""
    link = tmp_path / "stdout"
    link.symlink_to("/dev/null")
    with pytest.raises(InputError, match="character device"):
        atomic_write(link, "x", force=True)
    assert link.is_symlink() and os.readlink(link) == "/dev/null"


def test_commit_without_force_refuses_a_file_that_appeared(tmp_path):
    """A file created between the check and the commit is kept: the commit is a link, not a
    check-then-rename; the temp file stays for the caller to remove."""
    p = tmp_path / "out.txt"
    fd, tmp = make_temp(p)
    os.write(fd, b"mine")
    os.close(fd)
    p.write_text("theirs")
    with pytest.raises(InputError, match="exists"):
        commit_temp(tmp, p, force=False)
    assert p.read_text() == "theirs"
    commit_temp(tmp, p, force=True)
    assert p.read_text() == "mine" and not os.path.exists(tmp)


def test_stale_temp_of_a_dead_process_is_cleaned(tmp_path):
    """A temp file named after a process that is gone (a SIGKILL leftover) is removed by the
    next write to the same target; one of a live process (this one) is kept."""
    p = tmp_path / "out.json"
    child = mp.get_context("fork").Process(target=lambda: None)
    child.start()
    child.join()
    dead = tmp_path / f".out.json.kt{child.pid}-abc.tmp"
    live = tmp_path / f".out.json.kt{os.getpid()}-abc.tmp"
    other = tmp_path / f".other.json.kt{child.pid}-abc.tmp"
    for f in (dead, live, other):
        f.write_bytes(b"")
    atomic_write(p, "x", force=False)
    names = sorted(x.name for x in tmp_path.iterdir())
    assert names == sorted([p.name, live.name, other.name])
    assert clean_stale_temps(tmp_path / "other.json") == [other.name]

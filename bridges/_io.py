"""Writing outputs: a file appears whole or not at all, and nothing else is harmed.

Where an output goes decides how it is written (:func:`atomic_write`):

- a new path or an existing regular file: written to an unnamed temporary file in the same
  directory (``O_TMPFILE``, so that not even a kill leaves a stray file; a named ``.part``
  file where the file system lacks it) and renamed onto the path only when complete; an
  existing file keeps its permission bits;
- a symbolic link: the same, at the file the link points to (the link stays a link);
- a character device, a FIFO or ``-`` (standard output): streamed, since such a target cannot
  be replaced;
- a directory, a read-only file (no write bit, whoever runs) or a missing directory: refused
  with an ``OSError`` naming the path, before anything is written.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import stat
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

STDOUT = "-"


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_target(path: str | os.PathLike) -> tuple[Path, bool]:
    """Where a write to ``path`` lands and whether it is streamed; OSError if it may not.

    Returns
    -------
    target : Path
        ``path`` itself, or the file a symbolic link at ``path`` points to.
    streamed : bool
        True for a character device or a FIFO (written in place, not replaced).
    """
    path = Path(path)
    with contextlib.suppress(OSError):
        # a stream (or a link to one) is written as given: /dev/stdout leads to
        # /proc/self/fd/1 and on to "pipe:[...]", a name that resolves to nothing
        mode = os.stat(path).st_mode
        if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
            return path, True
    target = path.resolve() if path.is_symlink() else path
    try:
        info = target.stat()
    except FileNotFoundError:
        if not target.parent.is_dir():
            raise FileNotFoundError(f"directory does not exist: {target.parent}") from None
        return target, False
    if stat.S_ISDIR(info.st_mode):
        raise IsADirectoryError(f"{path} is a directory, not a file to write")
    if not stat.S_ISREG(info.st_mode):
        raise OSError(f"{path} is neither a regular file nor a stream: not written")
    # The write bits, not os.access: run as root, access() would allow anything.
    if not info.st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH):
        raise PermissionError(f"{path} is read-only: not overwritten")
    return target, False


def _files_read(path: Path) -> Iterator[Path]:
    """``path``, or every file under it when it is a directory (slices, a cache)."""
    if not path.is_dir():
        yield path
        return
    for root, _, names in os.walk(path):
        for name in names:
            yield Path(root) / name


def _identity(path: Path) -> tuple[int, int] | None:
    """(device, inode) of the regular file ``path`` leads to, None for anything else.

    Symbolic links and ``..`` are followed by the stat; hard links share the inode.
    """
    try:
        info = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    return (info.st_dev, info.st_ino) if stat.S_ISREG(info.st_mode) else None


def check_outputs(outputs, inputs) -> None:
    """Refuse, before any work, outputs that would replace a file read or cannot be written.

    Parameters
    ----------
    outputs : iterable of path-like
        Files a command will write (``"-"``, standard output, is always allowed).
    inputs : iterable of path-like
        Files it reads; a directory stands for every file under it (a directory of slices,
        a cache). Missing inputs are skipped (their reader names them).

    Raises
    ------
    ValueError
        An output is, through symbolic links, hard links or ``..``, one of the inputs.
    OSError
        An output cannot be written (see :func:`write_target`).
    """
    outputs = [Path(output) for output in outputs if str(output) != STDOUT]
    written = {identity: output for output in outputs
               if (identity := _identity(output)) is not None}
    for given in inputs if written else ():
        for read in _files_read(Path(given)):
            output = written.get(_identity(read))
            if output is not None:
                raise ValueError(f"the output {output} is the input {read}: "
                                 f"choose another -o")
    for output in outputs:
        write_target(output)


@contextlib.contextmanager
def output_lock(path: str | os.PathLike) -> Iterator[None]:
    """Hold the output ``path`` for one run: a second run locking it meanwhile is refused.

    Two runs that resume from and save to one file (two ``bridges simulate`` with different
    seeds) would otherwise both report success while one's result is lost. The lock is an
    ``flock`` on ``.<name>.lock`` beside the file (or directory) ``path`` resolves to; the
    file is removed on exit, and one left by a killed run holds no lock (the kernel drops it)
    and is taken over. The directory holding ``path`` must exist.

    Raises
    ------
    BlockingIOError
        Another run holds the lock.
    """
    target = Path(os.path.realpath(path))
    lock = target.parent / f".{target.name}.lock"
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise BlockingIOError(f"another run is writing {path} (it holds {lock}): wait "
                                  f"for it to finish or choose another -o") from None
        # a run ending between the open and the flock removed the file locked: lock anew
        held = os.fstat(fd)
        try:
            current = os.stat(lock)
        except FileNotFoundError:
            current = None
        if current is not None and (current.st_dev, current.st_ino) == (held.st_dev,
                                                                         held.st_ino):
            break
        os.close(fd)
    try:
        yield
    finally:
        os.unlink(lock)  # while still held, so that no other run holds a removed file
        os.close(fd)


@contextlib.contextmanager
def _stdout(mode: str) -> Iterator[IO]:
    stream = sys.stdout.buffer if "b" in mode else sys.stdout
    yield stream
    stream.flush()


def _name_unnamed(fd: int, target: Path) -> str:
    """Link the unnamed file ``fd`` under a fresh name beside ``target``, for the rename.

    linkat with AT_SYMLINK_FOLLOW on /proc/self/fd is how Linux names an O_TMPFILE file;
    Python calls linkat (rather than link, which would not follow) only when given a
    directory descriptor.
    """
    directory = os.open(target.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        while True:
            name = f".{target.name}.{os.urandom(6).hex()}.part"
            try:
                os.link(f"/proc/self/fd/{fd}", name, src_dir_fd=directory,
                        dst_dir_fd=directory, follow_symlinks=True)
                return str(target.parent / name)
            except FileExistsError:
                continue
    finally:
        os.close(directory)


class _Pending:
    """One output being written: a temporary file that becomes ``target`` on commit."""

    def __init__(self, path: str | os.PathLike, mode: str):
        self.target, self.streamed = write_target(path)
        self.temporary = None
        encoding = {} if "b" in mode else {"encoding": "utf-8"}
        if self.streamed:
            self.handle = open(self.target, mode, **encoding)
            return
        try:
            permissions = stat.S_IMODE(self.target.stat().st_mode)
        except FileNotFoundError:
            permissions = 0o666 & ~_current_umask()
        try:
            fd = os.open(self.target.parent, os.O_TMPFILE | os.O_WRONLY, permissions)
        except (AttributeError, OSError):  # no O_TMPFILE here: a named temporary file
            fd, self.temporary = tempfile.mkstemp(dir=self.target.parent,
                                                  prefix=f".{self.target.name}.", suffix=".part")
        os.fchmod(fd, permissions)
        self.handle = os.fdopen(fd, mode, **encoding)

    def close(self) -> None:
        """Flush the data to disk and give an unnamed file its temporary name."""
        if not self.streamed:
            self.handle.flush()
            os.fsync(self.handle.fileno())
            if self.temporary is None:
                self.temporary = _name_unnamed(self.handle.fileno(), self.target)
        self.handle.close()

    def commit(self) -> None:
        if not self.streamed:
            os.replace(self.temporary, self.target)
            self.temporary = None

    def discard(self) -> None:
        self.handle.close()
        if self.temporary is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.temporary)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO]:
    """Open ``path`` for writing by the rules of the module docstring.

    On any exception nothing is left behind: a temporary file is removed (or, unnamed,
    vanishes) and an existing file is untouched. ``"-"`` writes to standard output.
    """
    if str(path) == STDOUT:
        with _stdout(mode) as stream:
            yield stream
        return
    with atomic_writes([path], mode) as (handle,):
        yield handle


@contextlib.contextmanager
def atomic_writes(paths, mode: str = "wb") -> Iterator[list[IO]]:
    """Several outputs that appear together or not at all (a scan and its sidecar).

    Every file is written completely before the first is renamed into place; if a rename
    fails, the outputs already renamed are removed again.
    """
    pending: list[_Pending] = []
    try:
        for path in paths:
            pending.append(_Pending(path, mode))
        yield [item.handle for item in pending]
        for item in pending:
            item.close()
    except BaseException:
        for item in pending:
            item.discard()
        raise
    committed = []
    try:
        for item in pending:
            item.commit()
            committed.append(item)
    except BaseException:
        for item in committed:
            if not item.streamed:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(item.target)
        for item in pending:
            item.discard()
        raise


def save_figure(figure, path: str | os.PathLike, **savefig_kwargs) -> Path:
    """Save a matplotlib figure atomically, creating the directory if needed.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
    path : str or path-like
        Target file; its suffix (``.png``, ``.pdf``, ``.svg``...) sets the format.
    **savefig_kwargs
        Passed to :meth:`matplotlib.figure.Figure.savefig` (``dpi``, ``bbox_inches``...).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    file_format = path.suffix.lstrip(".").lower()
    if not file_format:
        raise ValueError(f"figure path {path} needs a suffix naming its format")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as handle:
        figure.savefig(handle, format=file_format, **savefig_kwargs)
    return path

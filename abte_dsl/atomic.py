"""Files the user names, handled so that nothing is lost: atomic output, output folders swapped in only
over our own, and bounded reads of regular files.

- A file is written to a temporary file beside the target and renamed into place, so an interrupted or
  failed run never leaves a half-written file; it gets the mode of the file it replaces, or for a new
  file the one the umask gives (0644 by default), never the temporary file's 0600.
- A run's output folder (:class:`OutputFolder`) is written as a whole into a staging folder beside it,
  then swapped in, and only over a folder that is empty or holds :data:`MARKER` (abte wrote it). Any
  other folder, the current folder, a file, or a folder holding the run's inputs is refused before any
  work starts, so a run never deletes a user's file.
- While a run works, it holds a lock on ``.<out>.lock`` beside its folder (``flock``, released by the
  kernel when the process ends however it ends): a second run on the same folder is refused at once with
  the first one's process id, instead of the two racing to swap their folders in.
- Temporary files and staging folders are named after the process that made them; the next write near
  them removes those of processes that are gone (a SIGKILL leaves nothing that is not cleaned next time).
- Input is read only from regular files (a FIFO is never opened for reading, ``/dev/zero`` never read)
  and never past a byte limit.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

from .errors import AbteError, Position

MARKER = ".abte-output"
MARKER_TEXT = "Written by `abte run`; a later run may replace this folder as a whole.\n"


# ---------------------------------------------------------------------------------------------- files

def write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(path.parent, f".{path.name}.")
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}-", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise write_error(path, err) from None
    try:
        with os.fdopen(fd, "wb") as out:
            os.fchmod(out.fileno(), _mode(path))
            out.write(data)
            out.flush()
            os.fsync(out.fileno())  # the data is on disk before the name points at it
        os.replace(tmp, path)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise write_error(path, err) from None
        raise


def _mode(path: Path) -> int:
    """The mode of the regular file ``path`` replaces (``fmt g.xml -o g.xml`` keeps a 0600 file 0600), else
    the one the umask gives a new file."""
    try:
        info = os.stat(path)
    except OSError:
        return 0o666 & ~umask()
    return stat.S_IMODE(info.st_mode) if stat.S_ISREG(info.st_mode) else 0o666 & ~umask()


def write_text(path: str | Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def write_error(path: Path, err: OSError) -> AbteError:
    """An operating-system failure to write, as the user's error: where, why, and what to do."""
    hints = {errno.ENOSPC: "free some space and run again; nothing was replaced",
             errno.EDQUOT: "free some space and run again; nothing was replaced",
             errno.EROFS: "write to a folder on a writable file system",
             errno.EACCES: "write to a folder you may write to",
             errno.ENOTDIR: "a folder on the way is a file"}
    return AbteError(f"cannot write: {err.strerror or err}", Position(str(path)), hints.get(err.errno))


def umask() -> int:
    """The process's umask, read without changing it (setting it to read it races with other threads)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def child(folder: Path, name: str, suffix: str = "") -> Path:
    """``folder/name+suffix`` for a name that must be one file name inside ``folder`` (an id from a file)."""
    path = folder / f"{name}{suffix}"
    if (not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name
            or path.resolve().parent != folder.resolve()):
        raise AbteError(f"'{name}' cannot be used as a file name", Position(str(folder)),
                        "ids may not contain path separators")
    return path


# ---------------------------------------------------------------------------------------------- reading

SYSTEM = ("proc", "sys", "dev")  # the kernel's own file systems: their "regular" files are the system's state


def refusal(path: str | Path) -> str | None:
    """Why ``path`` is no input file (``not a regular file (a FIFO)``), or None for a regular file.
    A file of ``/proc``, ``/sys`` or ``/dev`` is refused too, whatever its type: ``/proc/self/environ``
    is a regular file holding the environment, which no scenario, grammar or tree is."""
    try:
        info = os.stat(path)
        resolved = Path(path).resolve()
    except (OSError, ValueError):
        return None  # reading it says why
    if not stat.S_ISREG(info.st_mode):
        return f"not a regular file ({_kind(info.st_mode)})"
    if len(resolved.parts) > 1 and resolved.parts[1] in SYSTEM:
        return f"not a regular file (a file of the system's /{resolved.parts[1]})"
    return None


def read_bytes(path: str | Path, limit: int) -> bytes:
    """The contents of the regular file ``path``, at most ``limit`` bytes (else an error at the file)."""
    path = Path(path)
    where = Position(str(path))
    try:
        info = os.stat(path)
        refused = refusal(path)
        if refused:
            raise AbteError(refused, where, "give the path of a file")
        if info.st_size > limit:
            raise AbteError(f"file is {info.st_size} bytes, over the {limit}-byte limit", Position(str(path), 1, 1))
        # O_NONBLOCK: should the file be swapped for a FIFO after the stat, opening it still returns at once
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise AbteError("not a regular file", where, "give the path of a file")
            data = f.read(limit + 1)
    except OSError as err:
        raise AbteError(f"cannot read file: {err.strerror or err}", where) from None
    if len(data) > limit:
        raise AbteError(f"file is over the {limit}-byte limit", Position(str(path), 1, 1))
    return data


def _kind(mode: int) -> str:
    kinds = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "not a file")


# ---------------------------------------------------------------------------------------------- stale work

def alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # it exists, owned by someone else
    return True


def clean_stale(folder: Path, prefix: str) -> None:
    """Remove ``prefix<pid>-….tmp`` temporary files in ``folder`` whose process is gone."""
    try:
        leftovers = [p for p in folder.glob(f"{glob_escape(prefix)}*.tmp") if p.is_file()]
    except OSError:
        return
    for path in leftovers:
        m = re.match(r"(\d+)-", path.name[len(prefix):])
        if m and not alive(int(m[1])):
            path.unlink(missing_ok=True)


def glob_escape(text: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", text)


# ---------------------------------------------------------------------------------------------- folders

class OutputFolder:
    """A run's output folder: checked when made (before any work), written into :attr:`staging` inside
    ``with``, then swapped in by :meth:`commit` on success or dropped by :meth:`discard` on any failure."""

    def __init__(self, out: str | Path, inputs: Iterable[str | Path] = ()):
        self.given = str(out)
        target = Path(out).resolve()
        _check_parent(target, self.given)
        self.lock = FolderLock(target, self.given)
        try:
            self.out = check_folder(out, inputs)
        except BaseException:
            self.lock.release()
            raise
        self.staging = self.out.parent / f".{self.out.name}.partial-{os.getpid()}"

    def __enter__(self) -> Path:
        """Make the staging folder (removed again if even that is interrupted)."""
        shutil.rmtree(self.staging, ignore_errors=True)
        try:
            self.staging.mkdir()
            (self.staging / MARKER).write_text(MARKER_TEXT)
        except BaseException as err:
            self.discard()
            if isinstance(err, OSError):
                raise write_error(self.out, err) from None
            raise
        return self.staging

    def __exit__(self, kind, err, tb) -> None:
        try:
            if kind is None:
                self.commit()
            else:
                self.discard()
                if isinstance(err, OSError):
                    raise write_error(self.out, err) from None
        finally:
            self.lock.release()

    def commit(self) -> None:
        """Swap the staging folder in; the previous output (ours, or an empty folder) is removed after."""
        _check_replaceable(self.out, self.given)
        old = self.out.parent / f".{self.out.name}.old-{os.getpid()}"
        shutil.rmtree(old, ignore_errors=True)
        if self.out.exists():
            self.out.rename(old)
        self.staging.rename(self.out)
        shutil.rmtree(old, ignore_errors=True)

    def discard(self) -> None:
        shutil.rmtree(self.staging, ignore_errors=True)


class FolderLock:
    """An exclusive ``flock`` on ``.<folder>.lock`` beside ``folder``, taken at once or refused with the
    holder's process id. The file is removed on release; a run that opened it just before holds a lock
    on a name that no longer exists, so taking the lock checks that the file locked is the one named
    (else it tries again with the new one)."""

    def __init__(self, folder: Path, given: str):
        self.path = folder.parent / f".{folder.name}.lock"
        while True:
            try:
                self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666 & ~umask())
            except OSError as err:
                raise write_error(self.path, err) from None
            try:
                fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.read(self.fd, 32).decode("ascii", "replace").strip()
                os.close(self.fd)
                raise AbteError(f"another run (process {holder or 'unknown'}) is writing this output folder",
                                Position(given), "wait for it to finish, or choose another --out") from None
            if self._still_named():
                break
            os.close(self.fd)
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"{os.getpid()}\n".encode("ascii"))

    def _still_named(self) -> bool:
        try:
            return os.path.samestat(os.fstat(self.fd), os.stat(self.path))
        except FileNotFoundError:
            return False

    def release(self) -> None:
        if self.fd is None:
            return
        self.path.unlink(missing_ok=True)  # while still holding it: whoever opens the name next makes a new file
        os.close(self.fd)
        self.fd = None


def check_folder(out: str | Path, inputs: Iterable[str | Path] = ()) -> Path:
    """``out`` resolved, once it is known that a run may replace it; an :class:`AbteError` otherwise.
    Stale staging folders of dead processes beside it are cleaned (or restored, see :func:`clean_folders`)."""
    given = str(out)
    target = Path(out).resolve()
    where = Position(given)
    cwd = Path.cwd().resolve()
    if target == cwd or cwd.is_relative_to(target):
        raise AbteError("the output folder may not be the current folder or one above it", where,
                        "the folder is replaced as a whole; name a new one, e.g. --out out")
    for path in inputs:
        if Path(path).resolve().is_relative_to(target):
            raise AbteError(f"the output folder holds the input {path}", where,
                            "the folder is replaced as a whole; choose another --out")
    _check_parent(target, given)
    clean_folders(target)
    _check_replaceable(target, given)
    return target


def _check_parent(target: Path, given: str) -> None:
    where = Position(given)
    ancestor = target.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise AbteError(f"{ancestor} is a file, not a folder", where, "choose an --out whose parents are folders")
    try:
        if os.statvfs(ancestor).f_flag & os.ST_RDONLY:
            raise AbteError("cannot write: read-only file system", where, "write to a folder on a writable file system")
    except OSError:
        pass
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise AbteError(f"cannot write in {ancestor}: permission denied", where, "write to a folder you may write to")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise write_error(target, err) from None


def _check_replaceable(target: Path, given: str) -> None:
    where = Position(given)
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        raise AbteError("the output folder is a file", where, "choose a new folder for --out")
    if target.is_dir() and not (target / MARKER).is_file() and any(target.iterdir()):
        raise AbteError("the output folder holds files abte did not write", where,
                        "a run replaces its output folder as a whole; choose a new or empty folder, "
                        "or remove this one yourself")


def clean_folders(out: Path) -> None:
    """Remove the staging folders beside ``out`` of processes that are gone. A process killed in the middle
    of the swap leaves the previous output as ``.<out>.old-<pid>`` and no ``out``: that is put back."""
    prefix = f".{out.name}."
    try:
        leftovers = sorted(p for p in out.parent.glob(f"{glob_escape(prefix)}*") if p.is_dir() and not p.is_symlink())
    except OSError:
        return
    for path in leftovers:
        rest = path.name[len(prefix):]
        m = re.fullmatch(r"(partial|old)-(\d+)", rest)
        if not m or alive(int(m[2])) or not _ours(path):
            continue
        if m[1] == "old" and not out.exists():
            path.rename(out)
        else:
            shutil.rmtree(path, ignore_errors=True)


def _ours(path: Path) -> bool:
    return (path / MARKER).is_file() or not any(path.iterdir())

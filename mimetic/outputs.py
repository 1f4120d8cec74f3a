"""Writing outputs without losing what was there.

Atomic replacement: :func:`atomic_write_bytes` / :func:`atomic_write_text` / :func:`write_json`
write into a hidden sibling of the target and move it into place (``os.replace``) only once it
is complete; :func:`atomic_path` gives such a sibling to writers that want a file name
(``savefig``, ``np.savez``). A failure half-way (a full disk, an exception, Ctrl-C) leaves the
old file byte-identical. New files get the usual ``0o666 & ~umask`` mode, a replaced file keeps
its mode.

The policy, checked by the command line *before* any long work starts
(:func:`check_output_file`, :func:`check_output_folder`): an output is never

- an input of the same command (resolved paths, symlinks followed, hard links seen);
- a non-regular file: a symlink, a FIFO, a device node, a socket is refused, never replaced;
  a folder where a file is expected;
- an existing file the command did not create, unless ``--force``. A folder written by
  mimetic holds the marker :data:`MARKER` (the command and the files it wrote), so rerunning
  into it is fine; a non-empty folder without the marker needs ``--force``;
- under a file, or in a folder the user cannot write (a probe file is created and removed).

Each refusal is an :class:`OutputError` (a :class:`~mimetic.errors.MimeticError`: the CLI
prints one line and exits 2) naming the option and the path. :func:`record_status` writes
``{"status": "interrupted" | "failed", "reason": ...}`` into a run's status files when the run
is stopped by Ctrl-C or fails.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from mimetic.errors import MimeticError

__all__ = ["MARKER", "OutputError", "atomic_path", "atomic_write_bytes", "atomic_write_text",
           "check_output_file", "check_output_folder", "mark_folder", "owned_files",
           "record_status", "same_file", "staged_files", "write_json"]

#: marker file of a folder written by mimetic (JSON: command, files written)
MARKER = ".mimetic-run.json"


class OutputError(MimeticError):
    """An output path the command refuses to write (see the module doc)."""

    def __init__(self, option: str, path: str | Path, problem: str) -> None:
        self.option, self.path = option, str(path)
        super().__init__(f"{option} {path}: {problem}")


# -- atomic writes ------------------------------------------------------------------------------

def _umask() -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _new_mode(target: Path) -> int:
    try:
        st = os.stat(target)
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    return 0o666 & ~_umask()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a hidden sibling of ``path`` (same suffix) to write; moved onto ``path`` when the
    block ends without an exception, removed otherwise (the old file survives)."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".part{target.suffix}",
                               dir=target.parent if str(target.parent) else ".")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, _new_mode(target))
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (hidden sibling, fsync, then ``os.replace``)."""
    target = Path(path)
    with atomic_path(target) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    return target


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, data: Mapping[str, Any]) -> Path:
    """Write ``data`` as indented, key-sorted JSON, atomically."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


@contextlib.contextmanager
def staged_files(folder: str | Path) -> Iterator[Path]:
    """Yield a hidden staging folder inside ``folder`` for writers that write several files
    (plots, logs); when the block ends without an exception each file is moved into ``folder``
    (one ``os.replace`` each: every file is old or new, never half-written). The staging folder
    is removed in any case."""
    out = Path(folder)
    stage = Path(tempfile.mkdtemp(prefix=".staging-", dir=out))
    try:
        yield stage
        for f in sorted(stage.iterdir()):
            os.replace(f, out / f.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


# -- the output policy ----------------------------------------------------------------------------

def same_file(a: str | Path, b: str | Path) -> bool:
    """True if ``a`` and ``b`` name the same file (symlinks followed, hard links seen)."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): compare the resolved paths
        return Path(a).resolve() == Path(b).resolve()


def _node_kind(mode: int) -> str | None:
    """What a non-regular file is, or None for a regular file."""
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) else "not a regular file"


def _check_writable(folder: Path, option: str, target: Path) -> None:
    """The nearest existing ancestor of ``folder`` is a folder the user can write into."""
    probe = folder if str(folder) else Path(".")
    while not os.path.lexists(probe) and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(option, target, f"{probe} is a file, not a folder: cannot write "
                                          "under it")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".mimetic-probe-", dir=probe)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputError(option, target, f"cannot write into {probe}: "
                                          f"{exc.strerror or exc}") from None


def _check_node(path: Path, option: str) -> bool:
    """False if ``path`` does not exist; True for a regular file; refuses anything else."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return False
    except NotADirectoryError:  # a path under a file: say which
        _check_writable(path.parent, option, path)
        raise
    except OSError as exc:
        raise OutputError(option, path, f"cannot inspect it: {exc.strerror or exc}") from None
    kind = _node_kind(mode)
    if kind == "a folder":
        raise OutputError(option, path, "is a folder: expected a file path")
    if kind is not None:
        raise OutputError(option, path, f"is {kind}: refusing to replace it (write to "
                                        "another path)")
    return True


def _check_inputs(path: Path, option: str, inputs: Iterable[str | Path]) -> None:
    for inp in inputs:
        if inp is not None and same_file(path, inp):
            raise OutputError(option, path, f"is an input of this command ({inp}): choose "
                                            "another output path")


def check_output_file(path: str | Path, *, option: str = "--out",
                      inputs: Iterable[str | Path] = (), force: bool = False,
                      owned: bool = False) -> Path:
    """Refuse an output file that breaks the policy of the module doc; returns it.

    Args:
        path: the file to be written.
        option: the command-line option that named it (for the message).
        inputs: the command's input files.
        force: replace an existing regular file not written by mimetic.
        owned: the file is known to be this command's (listed in its folder's marker).

    Raises:
        OutputError: naming the option, the path and what to do.
    """
    p = Path(path)
    _check_inputs(p, option, inputs)
    if _check_node(p, option) and not (force or owned or p.name in owned_files(p.parent)):
        raise OutputError(option, p, "exists: pass --force to replace it, or choose another "
                                     "path")
    _check_writable(p.parent, option, p)
    return p


def owned_files(folder: str | Path) -> set[str]:
    """Names of the files mimetic wrote into ``folder`` (its marker), empty without one."""
    try:
        info = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
        return {str(f) for f in info.get("files", [])} if isinstance(info, dict) else set()
    except (OSError, ValueError):
        return set()


def check_output_folder(path: str | Path, *, option: str = "--out",
                        files: Iterable[str] = (), inputs: Iterable[str | Path] = (),
                        force: bool = False) -> Path:
    """Refuse an output folder (and the ``files`` it will get) that breaks the policy.

    A folder that exists must be a folder; if it is not empty it must hold the marker
    :data:`MARKER` (a folder mimetic wrote) unless ``force``. Each of ``files`` inside it must
    be absent or a regular file, and none may be an input.

    Raises:
        OutputError: naming the option, the path and what to do.
    """
    out = Path(path)
    inputs = [i for i in inputs if i is not None]
    if os.path.lexists(out):
        if not out.is_dir():
            raise OutputError(option, out, "exists and is not a folder: expected a folder")
        marked = (out / MARKER).is_file()
        if not marked and not force and any(out.iterdir()):
            raise OutputError(option, out, f"folder exists, is not empty and was not written "
                                           f"by mimetic (no {MARKER} in it): pass --force to "
                                           "write into it, or choose another folder")
    _check_writable(out, option, out)
    for name in files:
        f = out / name
        _check_inputs(f, option, inputs)
        _check_node(f, option)
    return out


def mark_folder(path: str | Path, command: str, files: Iterable[str]) -> Path:
    """Create the folder ``path`` if needed and record in its marker that ``command`` writes
    ``files`` there (added to the files recorded before)."""
    out = Path(path)
    out.mkdir(parents=True, exist_ok=True)
    names = sorted(owned_files(out) | {str(f) for f in files})
    return write_json(out / MARKER, {"written_by": "mimetic", "command": command,
                                     "files": names})


@contextlib.contextmanager
def record_status(paths: Iterable[str | Path], info: Mapping[str, Any]) -> Iterator[None]:
    """Run the block; if Ctrl-C or an exception stops it, write ``info`` with ``status``
    (``"interrupted"`` / ``"failed"``) and ``reason`` into every file of ``paths``, then
    re-raise. (On success the block writes its own results, with ``"status": "ok"``.)"""
    targets = [Path(p) for p in paths if p is not None]
    try:
        yield
    except KeyboardInterrupt:
        _write_status(targets, info, "interrupted", "interrupted (Ctrl-C / SIGINT) before the "
                                                    "end: the results are incomplete")
        raise
    except Exception as exc:
        reason = str(exc) if isinstance(exc, MimeticError) else f"{type(exc).__name__}: {exc}"
        _write_status(targets, info, "failed", reason)
        raise


def _write_status(targets: list[Path], info: Mapping[str, Any], status: str,
                  reason: str) -> None:
    for p in targets:
        with contextlib.suppress(OSError):  # never hide the original error behind this one
            write_json(p, {**info, "status": status, "reason": reason})

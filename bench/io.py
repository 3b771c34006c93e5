"""One home for the bench's file handling: inputs read with one-line errors, outputs written
atomically into places the program owns, advisory locks, and the CMU data folder.

Why: a test-bench people trust never destroys their files. The rules, for every command:

- **Atomic**: every output file is written to a temporary file beside it (``.NAME.PID-RAND.tmp``)
  and renamed into place (``os.replace``), so a killed run leaves the old file or the new one,
  never a truncated one. :func:`atomic_path` is the one implementation.
- **Owned**: a folder an avatar-bench command writes into carries a manifest ``.avatar-bench.json``
  naming the command that owns it and the files it wrote. A non-empty folder that is not the same
  command's earlier output is refused (:data:`MSG_OUT_NOT_EMPTY`) unless ``--force``, and even
  then only the files the command writes are replaced: nothing is ever deleted that the program
  did not create. A single output file (``convert --out``) may replace only a file an avatar-bench
  command wrote there before (listed in the folder's manifest), unless ``--force``.
- **Locked**: long runs that fill a folder (sweep, corpus) hold an advisory ``flock`` on it
  (bench.locks); a second run refuses at once and names the holder's PID.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import BenchError

MANIFEST = ".avatar-bench.json"
LOCK_FILE = ".avatar-bench.lock"
DATA_ENV = "AVATAR_ADAPT_DATA"

MSG_OUT_NOT_EMPTY = ("{path}: folder is not empty and not an earlier `{command}` output; "
                     "choose a new or empty folder, or pass --force (replaces only the files "
                     "`{command}` writes)")
MSG_OUT_NOT_DIR = "{path}: exists and is not a folder (expected an output folder)"
MSG_OUT_IS_DIR = "{path}: is a folder (expected an output file name)"
MSG_OUT_NOT_OURS = ("{path}: exists and was not written by avatar-bench; choose another name "
                    "or pass --force to replace it")
MSG_OUT_IS_INPUT = "{path}: is also the input; choose another output name"
MSG_OUT_UNWRITABLE = "{path}: cannot write ({reason})"
MSG_IN_MISSING = "{path}: no such {what}"
MSG_IN_IS_DIR = "{path}: is a folder, expected {a} {what}"
MSG_IN_NOT_DIR = "{path}: is not a folder, expected {a} {what}"
MSG_IN_UNREADABLE = "{path}: cannot read {what} ({reason})"
MSG_IN_NOT_UTF8 = "{path}: line {line}: not UTF-8 text (byte 0x{byte:02x}); expected {a} {what}"
MSG_IN_BINARY = "{path}: line {line}: NUL byte, a binary file; expected {a} {what}"

_TMP_RE = re.compile(r"^\..+\.(\d+)-[0-9a-f]{8}\.tmp(\.[A-Za-z0-9]+)?$")


def article(word: str) -> str:
    """"a" or "an" before ``word`` (by its first letter)."""
    return "an" if word[:1].lower() in "aeiou" else "a"


class OutputError(BenchError):
    """An output path cannot be used without destroying something (or cannot be written)."""


class InputError(BenchError):
    """An input file is missing, a folder, unreadable or not text."""


# ------------------------------------------------------------------------------------ inputs


def check_input(path: str | os.PathLike, what: str = "file") -> Path:
    """``path`` as a Path if it is an existing regular file, else :class:`InputError`."""
    p = Path(path)
    if p.is_dir():
        raise InputError(MSG_IN_IS_DIR.format(path=p, a=article(what), what=what))
    if not p.exists():
        raise InputError(MSG_IN_MISSING.format(path=p, what=what))
    return p


def check_input_dir(path: str | os.PathLike, what: str = "folder") -> Path:
    """``path`` as a Path if it is an existing folder, else :class:`InputError`."""
    p = Path(path)
    if not p.exists():
        raise InputError(MSG_IN_MISSING.format(path=p, what=what))
    if not p.is_dir():
        raise InputError(MSG_IN_NOT_DIR.format(path=p, a=article(what), what=what))
    return p


def decode_text(data: bytes, path: str | os.PathLike, what: str = "text file") -> str:
    """``data`` decoded as UTF-8 (a byte-order mark dropped), or :class:`InputError` naming the
    line of the first bad byte (a NUL byte counts as bad: binary files are not text)."""
    nul = data.find(b"\0")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise InputError(MSG_IN_NOT_UTF8.format(path=path, line=line, byte=data[e.start],
                                                a=article(what), what=what)) from None
    if nul >= 0:
        raise InputError(MSG_IN_BINARY.format(path=path, line=data.count(b"\n", 0, nul) + 1,
                                              a=article(what), what=what))
    return text


def read_text(path: str | os.PathLike, what: str = "text file") -> str:
    """The UTF-8 text of ``path``; every failure is one :class:`InputError` line naming it."""
    p = check_input(path, what)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise InputError(MSG_IN_UNREADABLE.format(path=p, what=what,
                                                  reason=e.strerror or e)) from None
    return decode_text(data, p, what)


def check_text(path: str | os.PathLike, what: str = "text file") -> Path:
    """``path`` if it is a readable UTF-8 text file (:func:`read_text`'s errors otherwise): for
    readers that would fail on a bad byte without naming the file and line."""
    read_text(path, what)
    return Path(path)


# ------------------------------------------------------------------------------- atomic files


def _tmp_name(final: Path) -> Path:
    """``.NAME.PID-RAND.tmp`` + the final suffix (writers that pick a format by suffix)."""
    return final.with_name(f".{final.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
                           f"{final.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is fsynced and renamed onto
    ``path`` (atomic on one file system), on any error removed. The one temp + rename of the
    bench: every output goes through here."""
    final = Path(path)
    if final.is_dir():
        raise OutputError(MSG_OUT_IS_DIR.format(path=final))
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(MSG_OUT_NOT_DIR.format(path=_first_file(final.parent))) from None
    except OSError as e:
        raise OutputError(MSG_OUT_UNWRITABLE.format(path=final.parent,
                                                    reason=e.strerror or e)) from None
    tmp = _tmp_name(final)
    try:
        yield tmp
        if not tmp.exists():
            raise OutputError(MSG_OUT_UNWRITABLE.format(path=final, reason="nothing written"))
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, final)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(MSG_OUT_UNWRITABLE.format(path=final, reason=e.strerror or e)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _first_file(p: Path) -> Path:
    """The first existing non-folder on the way to ``p`` (why ``mkdir`` failed)."""
    for q in [*reversed(p.parents), p]:
        if q.exists() and not q.is_dir():
            return q
    return p


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: str | os.PathLike, data: Any, **kw: Any) -> Path:
    """Write ``data`` as JSON to ``path`` atomically (``kw`` go to ``json.dumps``)."""
    kw.setdefault("default", json_default)
    return write_text(path, json.dumps(data, **kw) + "\n")


def json_default(o: Any) -> Any:
    """numpy scalars and arrays as plain JSON values."""

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def pid_alive(pid: int) -> bool:
    """Whether a process with this PID exists (it may belong to another user)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temps(folder: str | os.PathLike) -> int:
    """Remove the temporary files of :func:`atomic_path` in ``folder`` whose writer process is
    gone (a killed run); a live writer's files and anything else are left alone."""
    d = Path(folder)
    n = 0
    if not d.is_dir():
        return 0
    for p in d.iterdir():
        m = _TMP_RE.match(p.name)
        if m and p.is_file() and not pid_alive(int(m.group(1))):
            p.unlink(missing_ok=True)
            n += 1
    return n


# ----------------------------------------------------------------------------- ownership


def _read_manifest(folder: Path) -> dict[str, Any]:
    p = folder / MANIFEST
    try:
        data = json.loads(p.read_bytes().decode("utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_manifest(folder: Path, data: dict[str, Any]) -> None:
    write_json(folder / MANIFEST, data, indent=1, sort_keys=True)


@contextlib.contextmanager
def _dir_lock(folder: Path) -> Iterator[None]:
    """A short exclusive flock on the folder itself (manifest read-modify-write)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def record_files(folder: str | os.PathLike, names: list[str], command: str) -> None:
    """List ``names`` (relative paths) in ``folder``'s manifest as written by ``command``."""
    folder = Path(folder)
    with _dir_lock(folder):
        man = _read_manifest(folder)
        files = man.setdefault("files", {})
        if not isinstance(files, dict):
            files = man["files"] = {}
        for n in names:
            files[n] = command
        _write_manifest(folder, man)


class OutputDir:
    """An output folder the command owns (see the module docstring for the rules).

    ``OutputDir.claim(path, "adapt", force)`` creates or checks the folder; ``path(name)`` gives
    the final path of a file to write (refusing a file there that the command did not write,
    unless ``force``); ``write_text``/``write_json``/``atomic`` write through :func:`atomic_path`
    and record the file in the manifest. ``stage()`` collects several files and renames them all
    at the end, so a failed run changes none of them.
    """

    def __init__(self, root: Path, command: str, force: bool) -> None:
        self.root = root
        self.command = command
        self.force = force
        self._owners: tuple[str, ...] = ()
        self._claimed = False
        self._staged: list[tuple[Path, Path, str]] | None = None

    @classmethod
    def claim(cls, path: str | os.PathLike, command: str, force: bool = False,
              owners: tuple[str, ...] = ()) -> OutputDir:
        """The folder ``path`` for ``command``: new, empty, an earlier output of ``command`` (or
        of one of ``owners``, commands that write the same kind of folder), or with ``force``
        any folder (only the command's own files will be replaced). A folder that does not
        exist yet is created at the first write, so a run that fails first leaves nothing."""
        root = Path(path)
        if root.exists() and not root.is_dir():
            raise OutputError(MSG_OUT_NOT_DIR.format(path=root))
        blocker = _first_file(root)
        if blocker != root and blocker.exists():
            raise OutputError(MSG_OUT_NOT_DIR.format(path=blocker))
        od = cls(root, command, force)
        od._owners = owners
        if root.is_dir():
            od._ensure()
        return od

    def _ensure(self) -> None:
        """Create the folder if needed and take it over (checks of :meth:`claim`)."""
        if self._claimed:
            return
        root = self.root
        try:
            root.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise OutputError(MSG_OUT_NOT_DIR.format(path=_first_file(root))) from None
        except OSError as e:
            raise OutputError(MSG_OUT_UNWRITABLE.format(path=root, reason=e.strerror or e)
                              ) from None
        if not os.access(root, os.W_OK | os.X_OK):
            raise OutputError(MSG_OUT_UNWRITABLE.format(path=root, reason="permission denied"))
        with _dir_lock(root):
            man = _read_manifest(root)
            owner = man.get("owner")
            entries = [p.name for p in root.iterdir()
                       if p.name not in (MANIFEST, LOCK_FILE) and not _TMP_RE.match(p.name)]
            ours = owner is not None and (owner == self.command or owner in self._owners)
            if entries and not ours and not self.force:
                raise OutputError(MSG_OUT_NOT_EMPTY.format(path=root, command=self.command))
            if not ours:
                man["owner"] = self.command
                man.setdefault("files", {})
                _write_manifest(root, man)
        self._claimed = True

    def owns(self, name: str) -> bool:
        """Whether ``name`` (relative path) was written by an avatar-bench command here."""
        files = _read_manifest(self.root).get("files", {})
        return isinstance(files, dict) and name in files

    def path(self, name: str) -> Path:
        """Final path of the output file ``name``, checked: a folder there, or a file the
        command did not write (without ``force``), is refused."""
        self._ensure()
        p = self.root / name
        if p.is_dir():
            raise OutputError(MSG_OUT_IS_DIR.format(path=p))
        if p.exists() and not self.force and not self.owns(name):
            raise OutputError(MSG_OUT_NOT_OURS.format(path=p))
        return p

    def subdir(self, name: str) -> Path:
        """A sub-folder the command fills (cells/, clips/, plots/); recorded as its own."""
        self._ensure()
        p = self.root / name
        if p.exists() and not p.is_dir():
            raise OutputError(MSG_OUT_NOT_DIR.format(path=p))
        p.mkdir(parents=True, exist_ok=True)
        if not self.owns(name + "/"):
            record_files(self.root, [name + "/"], self.command)
        return p

    @contextlib.contextmanager
    def atomic(self, name: str) -> Iterator[Path]:
        """A temporary path for output ``name``; renamed into place on success (or at the end
        of the enclosing :meth:`stage`)."""
        final = self.path(name)
        if self._staged is not None:
            final.parent.mkdir(parents=True, exist_ok=True)
            tmp = _tmp_name(final)
            try:
                yield tmp
            except BaseException:
                tmp.unlink(missing_ok=True)
                raise
            self._staged.append((tmp, final, name))
            return
        with atomic_path(final) as tmp:
            yield tmp
        record_files(self.root, [name], self.command)

    def write_text(self, name: str, text: str) -> Path:
        with self.atomic(name) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return self.root / name

    def write_json(self, name: str, data: Any, **kw: Any) -> Path:
        kw.setdefault("default", json_default)
        return self.write_text(name, json.dumps(data, **kw) + "\n")

    @contextlib.contextmanager
    def stage(self) -> Iterator[OutputDir]:
        """Write several files, then rename them all: a failure inside changes no output."""
        self._staged = []
        try:
            yield self
            staged, self._staged = self._staged, None
            for tmp, _, _ in staged:
                with open(tmp, "rb") as f:
                    os.fsync(f.fileno())
            for tmp, final, _ in staged:
                os.replace(tmp, final)
            record_files(self.root, [n for _, _, n in staged], self.command)
        except BaseException:
            for tmp, _, _ in self._staged or []:
                tmp.unlink(missing_ok=True)
            self._staged = None
            raise


def output_file(path: str | os.PathLike, command: str, force: bool = False,
                inputs: tuple[str | os.PathLike | None, ...] = ()) -> Path:
    """Check ``path`` as a single output file of ``command``: not a folder, not one of the
    ``inputs``, and not an existing file that no avatar-bench command wrote (unless ``force``).
    Write it with :func:`write_output` / :func:`output_atomic`."""
    p = Path(path)
    if p.is_dir() or str(path).endswith(os.sep):
        raise OutputError(MSG_OUT_IS_DIR.format(path=p))
    for i in inputs:
        if i is not None and Path(i).exists() and p.exists() and os.path.samefile(i, p):
            raise OutputError(MSG_OUT_IS_INPUT.format(path=p))
    if p.exists() and not force:
        files = _read_manifest(p.parent).get("files", {})
        if not (isinstance(files, dict) and p.name in files):
            raise OutputError(MSG_OUT_NOT_OURS.format(path=p))
    return p


@contextlib.contextmanager
def output_atomic(path: str | os.PathLike, command: str) -> Iterator[Path]:
    """:func:`atomic_path` for a single output file, recorded in its folder's manifest (so a
    rerun may replace it). Check the path with :func:`output_file` first."""
    p = Path(path)
    with atomic_path(p) as tmp:
        yield tmp
    record_files(p.parent, [p.name], command)


def write_output(path: str | os.PathLike, text: str, command: str) -> Path:
    """Write a single output file's ``text`` atomically and record it."""
    with output_atomic(path, command) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


# ------------------------------------------------------------------------------ data folder


def data_dir() -> Path:
    """The CMU clips folder: ``$AVATAR_ADAPT_DATA``, else ``../shared/mocap/cmu`` beside the
    repository (it may not exist; callers check)."""
    env = os.environ.get(DATA_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "shared" / "mocap" / "cmu"

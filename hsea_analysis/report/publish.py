"""Putting the three report files in place together, and the output faults found on the way.

:class:`Staging` checks ``--out`` before any computing (a path through a file, a
pseudo-filesystem such as /proc or /sys, a read-only or full filesystem: :class:`OutputError`),
gives the build a temporary folder, and publishes the finished set:

* **swap** (the usual case): the temporary folder ``.<name>.tmp-<pid>-*`` beside ``--out``
  takes ``--out``'s place in one ``renameat2(RENAME_EXCHANGE)`` (Linux), or in two renames
  with roll-back when the exchange is not available; the old folder is then removed — only
  the files this tool wrote; anything else that appeared in it is moved back.
* **in place under a manifest** when ``--out`` cannot be renamed (a mount point, a parent
  folder that is not writable, or files in ``--out`` that the tool did not write): the
  manifest ``.hsea-report.json`` in ``--out`` first says ``replacing`` with the sha256 of the
  new files, then each file is replaced, then it says ``complete``.  A run that dies in
  between leaves a set that the next run detects and completes from the dead run's staging
  folder (or, when that is gone, reports and replaces).

The same publisher puts ``hsea-report compare``'s set in place: ``files`` names its
three files and ``folders`` its two report folders (A/, B/), built inside the staging folder
and swapped with it as one; a report folder holding a file the tool did not write makes the
set go in place (the sub-report is then published into it by its own :class:`Staging`).

A summary-only build publishes summary.json alone; ``drops`` names the files of a full build
(report.html, report.pdf) that its set does not have: they leave ``--out`` with the publication
(the manifest lists them with no digest, so a dead run's set is completed by removing them).

Temporary folders of dead runs (their PID in the name, no longer alive) are removed by the
next run; a folder ``.<name>.old-<pid>-*`` left by a run killed between its two renames is
renamed back first when ``--out`` is missing.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .cache import pid_alive
from .stages import ReportError

__all__ = ["MANIFEST", "OUTPUT_FILES", "OutputError", "Staging", "check_output_path",
           "exchange", "fs_type", "read_manifest", "writable_folder"]

OUTPUT_FILES = ("report.html", "report.pdf", "summary.json")
MANIFEST = ".hsea-report.json"
TOOL_FILES = frozenset((*OUTPUT_FILES, MANIFEST))
MIN_FREE_BYTES = 8 << 20  # a full report is ~7.5 MB; checked before computing
PSEUDO_FS = frozenset({"proc", "sysfs", "cgroup", "cgroup2", "devpts", "debugfs", "tracefs",
                       "securityfs", "pstore", "bpf", "configfs", "fusectl", "mqueue",
                       "efivarfs", "binfmt_misc", "devtmpfs", "autofs", "nsfs"})
_STAGE_PREFIX = ".hsea-stage-"


class OutputError(ReportError):
    """``--out`` cannot take the report; the message names the path and the reason."""


def _why(exc: OSError) -> tuple[str, str]:
    """(plain words, the system's reason) of an OSError of writing."""
    reason = exc.strerror or str(exc)
    hint = {errno.ENOSPC: "the filesystem is full", errno.EDQUOT: "the disk quota is used up",
            errno.EROFS: "the filesystem is read-only",
            errno.ENOTDIR: "a part of the path is a file, not a folder",
            errno.EACCES: "permission denied", errno.EPERM: "operation not permitted"}.get(
                exc.errno, reason)
    return hint, reason


def _fault(path: Path, exc: OSError, doing: str) -> OutputError:
    hint, reason = _why(exc)
    where = exc.filename or path
    return OutputError(f"cannot {doing} {where}: {hint} ({reason}); the previous report "
                       f"(if any) was left unchanged")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def fs_type(path: Path) -> str | None:
    """Filesystem type of the mount holding ``path`` (from /proc/self/mountinfo; Linux)."""
    try:
        lines = Path("/proc/self/mountinfo").read_text().splitlines()
    except OSError:
        return None
    best, kind = -1, None
    p = str(path)
    for line in lines:
        left, _, right = line.partition(" - ")
        fields = left.split()
        if len(fields) < 5 or not right:
            continue
        mnt = re.sub(r"\\([0-7]{3})", lambda m: chr(int(m.group(1), 8)), fields[4])
        if (p == mnt or p.startswith(mnt.rstrip("/") + "/")) and len(mnt) > best:
            best, kind = len(mnt), right.split()[0]
    return kind


def exchange(a: Path, b: Path) -> bool:
    """Swap the paths ``a`` and ``b`` atomically (Linux ``renameat2``); False if unsupported.

    Raises
    ------
    OSError
        When the kernel supports the call but the exchange fails (e.g. EXDEV, EBUSY).
    """
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def read_manifest(out_dir: Path) -> dict | None:
    """The manifest of ``out_dir`` (None when absent or unreadable)."""
    try:
        data = json.loads((Path(out_dir) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def check_output_path(path, option: str = "--out", *, folder: bool = True) -> Path:
    """The resolved output ``path`` after the checks that need no writing.

    Parameters
    ----------
    path : str or Path
        What the user gave.
    option : str
        The option that named it, for the messages (``"--out"``, ``"check --json"``).
    folder : bool
        ``path`` is a folder to write into (else a file to write).

    Raises
    ------
    OutputError
        For an empty path, one that cannot be resolved (a symlink loop), one on a pseudo
        filesystem (/proc), a file where a folder is wanted (or the reverse), a file among
        the folders above it.
    """
    if not str(path).strip():
        raise OutputError(f"{option}: the path is empty; give the "
                          f"{'folder' if folder else 'file'} to write")
    try:
        out = Path(os.path.abspath(path)).resolve()
    except (OSError, RuntimeError) as exc:
        raise OutputError(f"{option} {path} cannot be resolved ({exc})") from exc
    kind = fs_type(out)
    if kind in PSEUDO_FS:
        raise OutputError(f"{option} {path} is on the {kind} pseudo-filesystem, which "
                          f"cannot hold files; choose a folder on a disk")
    if folder and out.exists() and not out.is_dir():
        raise OutputError(f"{option} {path} exists and is not a folder")
    if not folder and out.is_dir():
        raise OutputError(f"{option} {path}: is a folder; give the name of a file")
    above = out.parent
    while not os.path.lexists(above) and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise OutputError(f"{option} {path}: a part of the path is a file, not a folder "
                          f"({above})")
    return out


def writable_folder(path, option: str = "--out") -> Path:
    """:func:`check_output_path`, then the folder created and a file written in it and removed.

    For the commands that write their files directly (``repair``, ``uncertainty``,
    ``check --json``'s folder): a read-only place fails before the computation, not after.

    Raises
    ------
    OutputError
        As :func:`check_output_path`, or naming the folder and why it cannot be written.
    """
    out = check_output_path(path, option)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out, prefix=".hsea-probe-"):
            pass
    except OSError as exc:
        hint, reason = _why(exc)
        raise OutputError(f"{option} {path}: cannot write into {exc.filename or out}: "
                          f"{hint} ({reason})") from exc
    return out


class Staging:
    """The temporary folder of one build and the checks and moves around it."""

    def __init__(self, out_dir, quiet: bool = False, *, files=OUTPUT_FILES, folders=(),
                 drops=()):
        self.files = tuple(files)
        self.folders = tuple(folders)
        #: tool files an earlier build may have left that this set does not have: removed
        #: when it is published (a summary-only build removes an older report.html/.pdf)
        self.drops = tuple(drops)
        self.tool = frozenset((*self.files, *self.drops, MANIFEST, *self.folders))
        self.requested = Path(out_dir)
        self.out = check_output_path(out_dir)  # a symlinked --out: work where it points
        self.quiet = quiet
        self.path: Path | None = None
        self.inplace = False
        self.notes: list[str] = []
        self._keep = False
        try:
            self.out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _fault(self.out.parent, exc, "create the folder") from exc

    # ------------------------------------------------------------------ before the build
    def _say(self, text: str) -> None:
        self.notes.append(text)
        if not self.quiet:
            import sys

            print(f"hsea-report: {text}", file=sys.stderr, flush=True)

    def recover(self) -> None:
        """Undo what dead runs left: a missing --out, a half-replaced set, temp folders."""
        parent, name = self.out.parent, self.out.name
        pat = re.compile(rf"^\.{re.escape(name)}\.(tmp|old)-(\d+)-")
        try:
            entries = sorted(os.listdir(parent))
        except OSError:
            entries = []
        for entry in entries:
            m = pat.match(entry)
            if not m or pid_alive(int(m.group(2))):
                continue
            path = parent / entry
            if m.group(1) == "old" and not self.out.exists():
                try:
                    os.rename(path, self.out)
                    self._say(f"restored {self.out} from {entry} (a run killed while "
                              f"swapping folders)")
                    continue
                except OSError:
                    pass
            if m.group(1) == "tmp" and self._repair_from(path):
                pass
            shutil.rmtree(path, ignore_errors=True)
        self._repair_from(None)
        try:
            inner = os.listdir(self.out) if self.out.is_dir() else []
        except OSError:
            inner = []
        for entry in inner:
            m = re.match(rf"^{re.escape(_STAGE_PREFIX)}(\d+)-", entry)
            if m and not pid_alive(int(m.group(1))):
                shutil.rmtree(self.out / entry, ignore_errors=True)

    def _repair_from(self, candidate: Path | None) -> bool:
        """Complete a set the manifest says is being replaced by a dead run."""
        man = read_manifest(self.out)
        if not man or man.get("state") != "replacing" or pid_alive(int(man.get("pid", 0))):
            return False
        stage = Path(man.get("stage", ""))
        if candidate is not None and candidate != stage:
            return False
        files = man.get("files", {})
        missing, absent = [], []
        for fname, digest in files.items():
            if fname == MANIFEST or fname not in self.tool:
                continue
            if digest is None:  # not part of that set: removed once the rest is in place
                absent.append(fname)
                continue
            if _sha256(self.out / fname) == digest:
                continue
            src = stage / fname
            if stage.name and _sha256(src) == digest:
                try:
                    self._move(src, self.out / fname)
                    continue
                except OSError:
                    pass
            missing.append(fname)
        for fname in absent if not missing else ():
            try:
                (self.out / fname).unlink(missing_ok=True)
            except OSError:  # a folder of that name, a read-only file: not a complete set
                missing.append(fname)
        if missing:
            self._say(f"the report files in {self.out} are a mixed set from an interrupted "
                      f"run (not from build {man.get('build_id')}: {', '.join(missing)}); "
                      f"this run replaces them")
            return False
        man["state"] = "complete"
        self._write_manifest(man, self.out)
        self._say(f"completed the report set in {self.out} left half-replaced by an "
                  f"interrupted run (build {man.get('build_id')})")
        return True

    def create(self) -> Path:
        """Make the temporary folder (beside --out, or inside it when it is a mount point).

        Raises
        ------
        OutputError
            When neither place is writable, or the filesystem has less than
            :data:`MIN_FREE_BYTES` (or 1.25 times the current report) free.
        """
        self.recover()
        out, parent = self.out, self.out.parent
        self.inplace = out.is_dir() and os.path.ismount(out)
        try:
            if self.inplace:
                self.path = Path(tempfile.mkdtemp(dir=out, prefix=f"{_STAGE_PREFIX}{os.getpid()}-"))
            else:
                self.path = Path(tempfile.mkdtemp(
                    dir=parent, prefix=f".{out.name}.tmp-{os.getpid()}-"))
        except OSError as exc:
            if self.inplace or not out.is_dir():
                raise _fault(out if self.inplace else parent, exc,
                             "write the report into") from exc
            try:  # a read-only parent but a writable --out: replace inside it
                self.path = Path(tempfile.mkdtemp(
                    dir=out, prefix=f"{_STAGE_PREFIX}{os.getpid()}-"))
                self.inplace = True
            except OSError:
                raise _fault(parent, exc, "write the report into") from exc
        if not self.inplace:  # the new folder gets the old one's mode (mkdtemp made it 0700)
            mode = (stat.S_IMODE(out.stat().st_mode) if out.is_dir()
                    else 0o777 & ~_umask())
            os.chmod(self.path, mode | 0o700)
        old = sum((out / n).stat().st_size for n in (
            *self.files, *(f"{d}/{n}" for d in self.folders for n in OUTPUT_FILES))
            if (out / n).is_file())
        need = max(MIN_FREE_BYTES, int(1.25 * old))
        st = os.statvfs(self.path)
        free = st.f_bavail * st.f_frsize
        if free < need:
            self.discard()
            raise OutputError(
                f"cannot write the report into {self.requested}: only {free / 1e6:.2f} MB free "
                f"on its filesystem, the report needs about {need / 1e6:.1f} MB; the previous "
                f"report (if any) was left unchanged")
        return self.path

    def folder(self, name: str) -> Path:
        """Where the report folder ``name`` (one of ``folders``) is built.

        Inside the staging folder, so that it is swapped in with the set; in ``--out``
        itself when the set goes in place (a mount point, or files the tool did not write),
        where the report's own :class:`Staging` publishes it.
        """
        return self.out / name if self.inplace or self._foreign() else self.path / name

    def scratch(self, name: str) -> Path:
        """A folder for intermediate files inside the staging folder (remove it when done)."""
        path = self.path / f".{name}"
        path.mkdir()
        return path

    @contextmanager
    def writing(self):
        """Turn an OSError from writing the staging folder (ENOSPC, EROFS, ...) into OutputError."""
        try:
            yield
        except OSError as exc:
            fname = str(exc.filename or "")
            ours = self.path is not None and fname.startswith(str(self.path))
            if ours or exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS):
                raise _fault(self.path or self.out, exc, "write") from exc
            raise

    # ------------------------------------------------------------------ publishing
    def _move(self, src: Path, dst: Path) -> None:
        try:
            os.replace(src, dst)
        except OSError as exc:
            if exc.errno != errno.EXDEV:
                raise
            fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=f".{dst.name}.tmp-{os.getpid()}-")
            try:
                with os.fdopen(fd, "wb") as fh, open(src, "rb") as fin:
                    shutil.copyfileobj(fin, fh)
                    fh.flush()
                    os.fsync(fh.fileno())
                os.replace(tmp, dst)
            except BaseException:
                if os.path.lexists(tmp):
                    os.unlink(tmp)
                raise
            os.unlink(src)

    def _write_manifest(self, man: dict, folder: Path) -> None:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{MANIFEST}.tmp-{os.getpid()}-")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(man, fh, indent=1, sort_keys=True)
                fh.write("\n")
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, folder / MANIFEST)
        except BaseException:
            if os.path.lexists(tmp):
                os.unlink(tmp)
            raise

    def publish(self, build_id: str) -> None:
        """Put the staged files in place together (see the module docstring)."""
        files = {n: _sha256(self.path / n) for n in self.files}
        files.update({n: None for n in self.drops})  # absent from this set
        man = {"build_id": build_id, "files": files, "pid": os.getpid(),
               "stage": str(self.path), "state": "complete",
               "written_by": "hsea_analysis (only the files listed here)"}
        try:
            if not self.inplace:
                self._write_manifest(man, self.path)
                if self._swap():
                    return
            self._replace_inside(man)
        except OSError as exc:
            raise _fault(self.out, exc, "put the new report in place in") from exc

    def _foreign(self) -> list[str]:
        try:
            names = [n for n in os.listdir(self.out) if n not in self.tool]
        except FileNotFoundError:
            return []
        for d in self.folders:  # a report folder of the set: only a report's files
            sub = self.out / d
            if sub.is_dir():
                names += [f"{d}/{n}" for n in os.listdir(sub) if n not in TOOL_FILES]
            elif os.path.lexists(sub):
                names.append(d)
        return sorted(names)

    def _swap(self) -> bool:
        """The folder swap; False when --out must be replaced inside instead."""
        out = self.out
        if not out.exists():
            try:
                os.rename(self.path, out)
                self.path = None
                return True
            except OSError as exc:
                if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                    raise
        if self._foreign():
            return False
        try:
            swapped = exchange(self.path, out)
        except OSError as exc:
            if exc.errno in (errno.EXDEV, errno.EBUSY):
                return False
            raise
        if swapped:
            old = self.path
        else:
            old = out.parent / f".{out.name}.old-{os.getpid()}-{os.urandom(4).hex()}"
            try:
                os.rename(out, old)
            except OSError as exc:
                if exc.errno in (errno.EXDEV, errno.EBUSY):
                    return False
                raise
            try:
                os.rename(self.path, out)
            except BaseException:
                os.rename(old, out)  # roll back: the old complete set stays
                raise
        self.path = None
        self._drop_old(old)
        return True

    def _drop_old(self, old: Path) -> None:
        """Remove the tool's files of the swapped-out folder; move anything else back."""
        for n in (*self.files, *self.drops, MANIFEST, *(f"{d}/{n}" for d in self.folders
                                                        for n in TOOL_FILES)):
            try:
                os.unlink(old / n)
            except OSError:
                pass
        for d in self.folders:
            try:
                os.rmdir(old / d)
            except OSError:
                pass
        try:
            os.rmdir(old)
            return
        except OSError:
            pass
        for n in os.listdir(old):  # appeared during the swap: the user's, keep it
            if not (self.out / n).exists():
                os.rename(old / n, self.out / n)
        try:
            os.rmdir(old)
        except OSError:
            self._say(f"files that appeared in {self.out} during the swap were kept in {old}")

    def _replace_inside(self, man: dict) -> None:
        man = dict(man, state="replacing")
        self._write_manifest(man, self.out)
        done = []
        try:
            for n in self.files:
                self._move(self.path / n, self.out / n)
                done.append(n)
            for n in self.drops:
                (self.out / n).unlink(missing_ok=True)
            for d in self.folders:  # staged before files of the user's appeared in --out
                if (self.path / d).is_dir():
                    sub = Staging(self.out / d, quiet=self.quiet)
                    sub.path = self.path / d
                    sub.publish(str((read_manifest(sub.path) or {}).get("build_id")))
        except OSError:
            self._keep = True  # the next run completes the set from this folder
            raise
        man["state"] = "complete"
        self._write_manifest(man, self.out)

    def discard(self) -> None:
        """Remove the staging folder (kept when an in-place replacement stopped halfway)."""
        if self.path is not None and not self._keep:
            shutil.rmtree(self.path, ignore_errors=True)
            self.path = None

"""Content-addressed, authenticated cache of expensive report stages (analyses, figures, formulas).

A stage's key is the sha256 of: the stage name, the parameters' SI values, the package
version, the sha256 of every source file the stage's module imports from ``hsea_analysis``
(transitively), and any extra inputs (e.g. the key of an upstream stage).  Change any of
them and the stage is recomputed; nothing else invalidates it.

Values are pickled, and every entry carries an HMAC-SHA256 of its kind, key and bytes under
a per-user secret key (:func:`secret_key`, a 0600 file in the user's config folder).  The
MAC is verified *before* anything is unpickled, so a file planted in the cache folder (by
another user, or in a folder someone sent you) is never unpickled: it is a miss, recomputed
and listed in :attr:`Cache.rejected`.  So is an entry that unpickles to the wrong shape
(``get(..., expect=...)``).  The default folder is the user's cache folder
(:func:`default_cache_dir`), created 0700; a folder owned by someone else or writable by
group or others is not used (:func:`unsafe_reason`).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import pickle
import re
import secrets
import stat
import tempfile
from pathlib import Path

from .._sources import module_closure, module_source_hash, source_file

__all__ = ["Cache", "default_cache_dir", "key_file", "module_closure", "module_source_hash",
           "params_fingerprint", "pid_alive", "prepare_cache_dir", "secret_key", "source_file",
           "unsafe_reason"]

_MAGIC = b"hsea-cache hmac-sha256 v1\n"
_MAC_LEN = 32
_TMP_RE = re.compile(r"^\.tmp-(\d+)-")


def default_cache_dir() -> Path:
    """``$HSEA_CACHE_DIR`` if set, else the user's cache folder (``platformdirs``).

    On Linux that is ``$XDG_CACHE_HOME/hsea_analysis`` (``~/.cache/hsea_analysis``).
    """
    env = os.environ.get("HSEA_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("hsea_analysis", appauthor=False))


def key_file() -> Path:
    """The per-user secret key's file: ``<user config folder>/hsea_analysis/cache-hmac.key``."""
    import platformdirs

    return Path(platformdirs.user_config_dir("hsea_analysis", appauthor=False)) / "cache-hmac.key"


def _owner_problem(st: os.stat_result, what: str, path: Path, bits: int) -> str | None:
    if hasattr(os, "geteuid") and st.st_uid != os.geteuid():
        return f"{what} {path} is owned by uid {st.st_uid}, not by this user ({os.geteuid()})"
    if st.st_mode & bits:
        return (f"{what} {path} has mode {stat.filemode(st.st_mode)} "
                f"(must not be {'readable or writable' if bits == 0o077 else 'writable'} "
                f"by group or others)")
    return None


_KEYS: dict[str, tuple[bytes, str]] = {}


def _read_key(path: Path) -> tuple[bytes | None, str]:
    """The key in ``path``, or None and why it cannot be used ("" when there is none)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        return None, ""
    except OSError as exc:
        return None, f"the key file {path} cannot be opened ({exc.strerror})"
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return None, f"the key file {path} is not a regular file"
        problem = _owner_problem(st, "the key file", path, 0o077)
        if problem:
            return None, problem
        text = os.read(fd, 256).decode("ascii", "replace").strip()
    finally:
        os.close(fd)
    if not re.fullmatch(r"[0-9a-f]{64}", text):
        return None, f"the key file {path} does not hold a 256-bit hex key"
    return bytes.fromhex(text), ""


def secret_key(path: Path | None = None) -> tuple[bytes, str]:
    """The per-user HMAC key and a note ("" when all is well); created once with ``secrets``.

    The key file must be a regular file owned by this user and neither readable nor writable
    by group or others; otherwise it is replaced by a new key (entries signed with the old
    one then become misses).  When no key file can be written, a key for this process only
    is used (nothing from earlier runs is trusted) and the note says so.
    """
    path = Path(path) if path is not None else key_file()
    cached = _KEYS.get(str(path))
    if cached is not None:
        return cached
    key, problem = _read_key(path)
    note = ""
    if key is None:
        new = secrets.token_bytes(32)
        try:
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".key-")  # mode 0600
            try:
                with os.fdopen(fd, "w") as fh:
                    fh.write(new.hex() + "\n")
                if problem:
                    os.replace(tmp, path)
                else:
                    try:
                        os.link(tmp, path)  # never clobbers a key another run just made
                    except FileExistsError:
                        pass
            finally:
                os.unlink(tmp) if os.path.lexists(tmp) else None
            key, again = _read_key(path)
            if key is None:
                raise OSError(again or "the new key file could not be read back")
            if problem:
                note = f"{problem}: replaced it by a new key (older cache entries are recomputed)"
        except OSError as exc:
            key = new
            note = (f"no cache key file could be written at {path} ({exc}); "
                    f"cache entries of earlier runs are not trusted")
    _KEYS[str(path)] = (key, note)
    return key, note


def unsafe_reason(root: Path) -> str | None:
    """Why the existing folder ``root`` must not be used as a cache (None when it may)."""
    try:
        st = os.stat(root)
    except OSError as exc:
        return f"the cache folder {root} cannot be read ({exc.strerror})"
    if not stat.S_ISDIR(st.st_mode):
        return f"the cache folder {root} is not a folder"
    return _owner_problem(st, "the cache folder", root, 0o022)


def prepare_cache_dir(root: Path) -> str | None:
    """Create ``root`` (mode 0700) if needed; None when usable, else the reason it is not."""
    root = Path(root)
    try:
        if not root.exists():
            root.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError as exc:
        return f"the cache folder {root} cannot be created ({exc.strerror})"
    return unsafe_reason(root)


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (a zombie counts as dead)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rpartition(b")")[2].split()[0] != b"Z"
    except OSError:
        return True


#: free-text fields of the envelope and ``[uncertainty]`` declarations: reasons for a reader
_TEXT_FIELDS = ("reason", "range_reason")


def params_fingerprint(params, text: bool = False) -> str:
    """sha256 of the resolved SI values of ``params``, of its readings (``[reading]``:
    which force error decides, how the stiffness changes), its envelopes and ``[uncertainty]``
    declarations; title, sources and comments excluded.

    The reasons written beside the envelopes and ``[uncertainty]`` laws are left out too; with
    ``text`` true, those of the ``[uncertainty]`` laws are kept (an envelope's reason is copied
    into the law that reads ``from = "envelope"``): only a stage that quotes them in its result
    (the uncertainty study) must be recomputed when a reason is reworded.
    """
    import dataclasses

    def decl(d: dict, keep: bool = False) -> dict:
        return d if keep else {k: v for k, v in d.items() if k not in _TEXT_FIELDS}

    data = params.as_dict()
    reading = getattr(params, "reading", None)
    if reading is not None:
        data = {**data, "reading": dataclasses.asdict(reading)}
    # the declared envelopes and [uncertainty] laws decide the envelopes and uncertainty stages
    data["envelopes"] = [decl(dataclasses.asdict(a)) for a in getattr(params, "envelopes", ())]
    data["uncertain"] = [decl(u.as_dict(), text) for u in getattr(params, "uncertain", ())]
    data["uncertain_problems"] = list(getattr(params, "uncertain_problems", ()))
    text_ = json.dumps(data, sort_keys=True, default=repr)
    return hashlib.sha256(text_.encode()).hexdigest()


class Cache:
    """Authenticated pickle store under ``root`` keyed by hex digests.

    ``enabled=False`` (``--no-cache``) recomputes every stage but still writes the fresh
    results, so the next run can use them.  Entries are read only when their HMAC (under
    :func:`secret_key`) verifies; everything else is a miss, recorded in :attr:`rejected`.
    """

    def __init__(self, root: Path, enabled: bool = True, key: bytes | None = None):
        self.root = Path(root)
        self.enabled = enabled
        self.hits: list[str] = []
        self.misses: list[str] = []
        self.written: list[tuple[str, str]] = []   # (kind, key) stored by this process
        self.rejected: list[tuple[str, str, str]] = []  # (kind, key, why) ignored entries
        self._trusted: set[tuple[str, str]] = set()
        if key is None:
            key, note = secret_key()
            self.notes = [note] if note else []
        else:
            self.notes = []
        self._key = key

    def trust(self, entries) -> None:
        """Read these (kind, key) entries even when disabled: fresh results of this run."""
        self._trusted.update((k, v) for k, v in entries)

    def has(self, key: str, kind: str = "stage") -> bool:
        """Whether an entry file exists (always False when disabled, unless trusted).

        Its authenticity is checked only by :meth:`get`.
        """
        if not self.enabled and (kind, key) not in self._trusted:
            return False
        return self._path(key, kind).is_file()

    def key(self, stage: str, *parts: str) -> str:
        """Digest of the stage name and its input fingerprints."""
        from .. import __version__

        h = hashlib.sha256()
        for part in (stage, __version__, *parts):
            h.update(str(part).encode() + b"\0")
        return h.hexdigest()

    def _path(self, key: str, kind: str) -> Path:
        return self.root / kind / f"{key}.pkl"

    def _mac(self, key: str, kind: str, payload: bytes) -> bytes:
        msg = _MAGIC + kind.encode() + b"\0" + key.encode() + b"\0" + payload
        return hmac.new(self._key, msg, hashlib.sha256).digest()

    def _reject(self, key: str, kind: str, why: str):
        if not any(r[:2] == (kind, key) for r in self.rejected):
            self.rejected.append((kind, key, why))
        self.misses.append(key)
        return False, None

    def get(self, key: str, kind: str = "stage", expect=None):
        """``(True, value)`` on a hit, ``(False, None)`` on a miss.

        A miss is also: an entry whose MAC does not verify (never unpickled), one that does
        not unpickle, or one for which ``expect(value)`` returns a reason (a string): the
        wrong shape.  These are listed in :attr:`rejected`.
        """
        if not self.enabled and (kind, key) not in self._trusted:
            self.misses.append(key)
            return False, None
        path = self._path(key, kind)
        try:
            with open(path, "rb") as fh:
                blob = fh.read()
        except FileNotFoundError:
            self.misses.append(key)
            return False, None
        except OSError as exc:
            return self._reject(key, kind, f"unreadable ({exc.strerror})")
        head = len(_MAGIC) + _MAC_LEN
        if len(blob) < head or not blob.startswith(_MAGIC):
            return self._reject(key, kind, "not an authenticated entry")
        mac, payload = blob[len(_MAGIC):head], blob[head:]
        if not hmac.compare_digest(mac, self._mac(key, kind, payload)):
            return self._reject(key, kind, "authentication failed (not written by this "
                                           "user's hsea_analysis, or altered)")
        try:
            value = pickle.loads(payload)  # authenticated: written by this user's own runs
        except Exception as exc:  # noqa: BLE001 - a class changed since: recompute
            return self._reject(key, kind, f"does not unpickle ({type(exc).__name__})")
        if expect is not None:
            try:
                why = expect(value)
            except Exception as exc:  # noqa: BLE001 - any failure of the check is a bad shape
                why = f"{type(exc).__name__}: {exc}"
            if why:
                return self._reject(key, kind, f"wrong shape: {why}")
        self.hits.append(key)
        return True, value

    def put(self, key: str, value, kind: str = "stage") -> bool:
        """Store ``value``; returns False (and leaves no file) when it cannot be stored."""
        path = self._path(key, kind)
        try:
            payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # noqa: BLE001 - an unpicklable value is simply not cached
            return False
        tmp = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".tmp-{os.getpid()}-")
            with os.fdopen(fd, "wb") as fh:
                fh.write(_MAGIC + self._mac(key, kind, payload) + payload)
            os.replace(tmp, path)
        except OSError:  # full disk, read-only folder: the result is just not cached
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
            return False
        self.written.append((kind, key))
        return True

    def clean_temp(self, pids=None) -> int:
        """Remove ``.tmp-<pid>-*`` files of dead processes (or of ``pids``); how many."""
        n = 0
        try:
            kinds = [d for d in self.root.iterdir() if d.is_dir()]
        except OSError:
            return 0
        for d in kinds:
            try:
                names = os.listdir(d)
            except OSError:
                continue
            for name in names:
                m = _TMP_RE.match(name)
                if not m:
                    continue
                pid = int(m.group(1))
                if (pid in pids) if pids is not None else not pid_alive(pid):
                    try:
                        os.unlink(d / name)
                        n += 1
                    except OSError:
                        pass
        return n

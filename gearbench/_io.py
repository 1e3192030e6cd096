"""Atomic file writes, temporaries named by their owner, file digests.

Every writer of the package goes through :func:`atomic_path` (a file) or :func:`temporary_dir`
(a folder that is renamed when complete): the data go to a temporary next to the target (same
file system), renamed onto the target only when complete; on any error the temporary is removed
and the target is left as it was.

A temporary's name carries its owner, ``.<stem>.<pid>@<host>-<random>.tmp[<suffix>]``, so the
leftovers of a killed writer can be told from the work of a live one: :func:`remove_stale_temporaries`
deletes only those whose owner process on this host no longer exists.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shutil
import socket
import tempfile
from contextlib import contextmanager
from pathlib import Path

_CHUNK = 1 << 20
# .<stem>.<pid>@<host>-<8 random chars of tempfile>.tmp<suffix>
_TEMPORARY = re.compile(r"^\.(?P<stem>.*)\.(?P<pid>\d+)@(?P<host>[^/@]+)-[a-z0-9_]{8}\.tmp(?P<suffix>\.[^/]*)?$")


def owner_tag() -> str:
    """``<pid>@<host>`` of this process, as written into the names of its temporaries."""
    return f"{os.getpid()}@{socket.gethostname()}"


def _prefix(stem: str) -> str:
    return f".{stem}.{owner_tag()}-"


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this host (a zombie counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by another user
        return True
    return True


def is_stale_temporary(name: str) -> bool:
    """Whether ``name`` is a temporary of a writer that no longer runs (a process of this host that has exited).

    Temporaries of live processes and of other hosts are never stale.
    """
    m = _TEMPORARY.match(name)
    return bool(m) and m["host"] == socket.gethostname() and not pid_alive(int(m["pid"]))


def remove_stale_temporaries(folder) -> list[Path]:
    """Delete the temporaries (files or folders) that dead writers left directly in ``folder``."""
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for p in folder.iterdir():
        if is_stale_temporary(p.name):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            removed.append(p)
    return removed


@contextmanager
def atomic_path(path):
    """Yield a temporary path next to ``path`` (same suffix); rename it onto ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_prefix(path.stem), suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        with open(tmp, "rb+") as f:  # the bytes reach the disk before the name does
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            # a write() error (ENOSPC, EFBIG) carries no path: name the file being written
            why = " (the file size limit of this process, ulimit -f, is reached)" if exc.errno == errno.EFBIG else ""
            raise type(exc)(exc.errno, f"{exc.strerror}{why}", str(path)) from exc
        raise


def temporary_dir(parent, stem: str) -> Path:
    """A new empty folder in ``parent`` named as a temporary of this process (mode 0755)."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=_prefix(stem), suffix=".tmp"))
    os.chmod(tmp, 0o755)
    return tmp


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(_CHUNK):
            h.update(block)
    return h.hexdigest()


def validated_toml(path, model, what: str, table: str | None = None, context: dict | None = None,
                   max_bytes: int = 10 << 20):
    """Read a TOML file and validate it with the pydantic ``model``.

    Every failure is a ValueError naming the file and, for invalid content, each offending key
    (``what``: e.g. "benchmark config"). ``table``: validate only that top-level table when present.
    The file must be a regular file of at most ``max_bytes``, nested at most
    :data:`gearbench._untrusted.MAX_DEPTH` levels (checked before parsing).  ``context``: the pydantic
    validation context.
    """
    import tomllib

    from pydantic import ValidationError

    from ._untrusted import MAX_DEPTH, check_depth, data_depth, regular_file
    from ._validate import pydantic_errors

    path = regular_file(path, f"{what} file", max_bytes)
    try:
        with open(path, "rb") as f:
            text = f.read().decode()
        check_depth(text, f"{path}", toml=True)
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from exc
    except OSError as exc:
        raise ValueError(f"{what} file {str(path)!r} cannot be read: {exc.strerror}") from exc
    if data_depth(data) > MAX_DEPTH:  # dotted keys nest without brackets
        raise ValueError(f"{path}: nested more than {MAX_DEPTH} levels deep (dotted keys or tables)")
    if table is not None:
        data = data.get(table, data)
    try:
        return model.model_validate(data, context=context)
    except ValidationError as exc:
        raise ValueError(f"{path}: {pydantic_errors(exc, model)}") from None


def write_bytes(path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path, obj, **kw) -> Path:
    return write_text(path, json.dumps(obj, **kw))


# -- resources: how much may be written or allocated ------------------------------------------
def free_disk(path) -> int:
    """Free bytes on the file system of ``path`` (or of its nearest existing parent)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return shutil.disk_usage(p).free


def total_memory() -> int:
    """Physical memory of this machine (bytes); 8 GiB when the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 << 30


def available_memory() -> int:
    """Memory available to a new allocation without swapping, in bytes.

    Linux ``MemAvailable``; elsewhere the physical memory.
    """
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return total_memory()

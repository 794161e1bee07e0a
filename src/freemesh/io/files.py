"""Atomic file writes: a file is either its old self or completely new, never half-written.

Every writer of the package goes through :func:`atomic_write`: the content goes to a fresh
temporary file beside the target (same directory, same extension, since some writers choose
the format from it) that is renamed over the target only once complete. A stage killed
half-way, a full disk or a failing writer leaves an existing file untouched and no temporary
file behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from freemesh.errors import one_line, printable


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a fresh temporary file beside ``path``, then rename it to ``path``.

    The temporary file is created with ``open(..., "x")`` rather than ``mkstemp`` so that the
    final file gets the usual umask-based permissions instead of ``0600``. Parent folders are
    created when missing. The temporary file is removed on any exception, ``KeyboardInterrupt``
    and the command line's SIGTERM included (they unwind through here).
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with _temporary_sibling(p) as tmp:
        write(tmp)
        os.replace(tmp, p)


@contextlib.contextmanager
def _temporary_sibling(path: Path) -> Iterator[Path]:
    directory = path.parent
    tmp: Path | None = None
    try:
        for _ in range(100):
            candidate = directory / f".{path.stem}.{secrets.token_hex(6)}.tmp{path.suffix}"
            try:
                # The name is remembered before the file exists, so that an interruption right
                # after the creation still removes it.
                tmp = candidate
                with open(candidate, "x"):
                    pass
                break
            except FileExistsError:
                tmp = None
                continue
        else:  # pragma: no cover - 100 collisions of 48 random bits
            raise OSError(f"cannot create a temporary file in '{directory}'")
        yield tmp
    finally:
        # After a successful os.replace the temporary name no longer exists.
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


def check_writable(directory: Path) -> str | None:
    """Why a file cannot be created in ``directory`` (None when it can): a probe file is made
    and removed, which also catches read-only mounts and ACLs that ``os.access`` misses."""
    try:
        with _temporary_sibling(directory / "freemesh-probe"):
            pass
    except OSError as exc:
        return f"is not writable ({printable(exc.strerror or type(exc).__name__)})"
    return None


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether paths ``a`` and ``b`` name one file: the same inode (hard and symbolic links
    too) or, when either does not exist yet, the same resolved path."""
    a, b = Path(a), Path(b)
    try:
        return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return a.resolve() == b.resolve()
    except (OSError, RuntimeError):  # a loop of links
        return False


#: Largest text file read as JSON (a domain of 10^6 points is about 40 MB): a bound on memory.
MAX_JSON_BYTES = 256 * 2**20
#: Most digits of a whole number in a JSON file (Python refuses more than 4300 anyway).
MAX_INT_DIGITS = 400


def read_json(path: str | Path, what: str, error: type[Exception]) -> Any:
    """A JSON file decoded; any failure is one ``error`` line naming the file (``what`` says
    what it should have been, e.g. "domain file"): missing, unreadable, larger than
    :data:`MAX_JSON_BYTES`, not JSON, nested past Python's recursion limit, or holding a whole
    number of more than :data:`MAX_INT_DIGITS` digits."""
    p = Path(path)
    shown = printable(str(p))
    regular_file(p, what, error, MAX_JSON_BYTES)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read {what} '{shown}': {one_line(exc)}") from None
    return decode_json(text, shown, error)


def regular_file(
    path: str | Path, what: str, error: type[Exception], max_bytes: int | None = None
) -> int:
    """The size of ``path`` when it is a regular file of at most ``max_bytes``; else one
    ``error`` line: missing, a directory, or a device, pipe or socket (a FIFO would block a
    read for ever and ``/dev/zero`` never end)."""
    import stat

    p = Path(path)
    shown = printable(str(p))
    try:
        info = p.stat()
    except FileNotFoundError:
        raise error(f"{what} '{shown}' does not exist") from None
    except OSError as exc:
        raise error(f"cannot read {what} '{shown}': {one_line(exc)}") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{what} '{shown}' is a directory")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{what} '{shown}' is not a regular file (a device, pipe or socket)")
    if max_bytes is not None and info.st_size > max_bytes:
        raise error(f"{what} '{shown}' has {info.st_size:,} bytes; at most {max_bytes:,} are read")
    return info.st_size


def decode_json(text: str, shown: str, error: type[Exception]) -> Any:
    """``text`` decoded as JSON, failures as one ``error`` line about ``shown`` (a file)."""
    try:
        return json.loads(text, parse_int=_bounded_int)
    except json.JSONDecodeError as exc:
        raise error(
            f"'{shown}' is not JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except RecursionError:
        raise error(f"'{shown}' is nested too deeply to be a geometry or mesh") from None
    except _LongNumber as exc:
        raise error(f"'{shown}' holds a number of {exc.digits:,} digits") from None


class _LongNumber(ValueError):
    def __init__(self, digits: int) -> None:
        super().__init__(digits)
        self.digits = digits


def _bounded_int(text: str) -> int:
    if len(text) > MAX_INT_DIGITS:
        raise _LongNumber(len(text.lstrip("-")))
    return int(text)


def write_text(text: str, path: str | Path) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(data: Any, path: str | Path) -> None:
    write_text(json.dumps(data, indent=2, sort_keys=False) + "\n", path)


def write_csv(frame, path: str | Path) -> None:
    """A pandas frame as CSV, without its index."""
    atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))


def write_parquet(frame, path: str | Path) -> None:
    """A pandas frame as Parquet, without its index."""
    atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


def write_npz(arrays: dict[str, Any], path: str | Path) -> None:
    """Numpy arrays, compressed (``path`` should end in ``.npz``)."""
    import numpy as np

    atomic_write(path, lambda tmp: np.savez_compressed(tmp, **arrays))

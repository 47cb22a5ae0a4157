"""Checks on the files catenaria reads and writes, made before any work.

Light on purpose (no numpy, no netCDF) so the command line can check a
case path before the heavy imports.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import CaseError

#: Suffix of the temporary name a file is written under (``.NAME.partial``).
PARTIAL_SUFFIX = ".partial"


def _usable_text(path: str | os.PathLike[str], what: str) -> str:
    """The path as text, refusing what no system call takes: an empty path or an embedded NUL byte.

    Both would otherwise surface as a ``ValueError`` from deep inside
    :mod:`pathlib` or :func:`os.stat` (``embedded null byte``, ``PosixPath('.')
    has an empty name``); an empty ``-o`` would also silently mean ``.``.
    """
    try:
        text = os.fspath(path)
    except TypeError:
        raise CaseError(f"{what} {path!r}: must be a path (text)") from None
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if text == "":
        raise CaseError(f"{what} '': the path is empty; give a name")
    if "\x00" in text:
        raise CaseError(f"{what} {text[:80]!r}: the path contains a NUL byte (\\x00), which no file name may hold")
    return text


def input_file(path: str | os.PathLike[str], what: str) -> Path:
    """Check that ``path`` is an existing regular file that may be read.

    A FIFO, a device or a directory is refused up front: opening a FIFO
    blocks until something writes to it, which a user would see as a hang.

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        How the file was given, for the message (``"case file"``,
        ``"--restart"``, ``"initial.file"``, ...).

    Returns
    -------
    Path

    Raises
    ------
    CaseError
        Missing, not a regular file, or not readable.
    """
    path = Path(_usable_text(path, what))
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise CaseError(f"{what} {str(path)!r}: cannot be read (file does not exist)") from None
    except OSError as err:
        raise CaseError(f"{what} {str(path)!r}: cannot be read ({err.strerror})") from None
    if stat.S_ISDIR(mode):
        raise CaseError(f"{what} {str(path)!r} is a directory, not a file")
    if not stat.S_ISREG(mode):
        kind = "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "not a regular file"
        raise CaseError(f"{what} {str(path)!r} is {kind}; give a regular file")
    if not os.access(path, os.R_OK):
        raise CaseError(f"{what} {str(path)!r}: permission denied")
    return path


def partial_path(path: str | os.PathLike[str]) -> Path:
    """The temporary name a file is written under before it is moved to ``path``."""
    path = Path(path)
    return path.with_name(f".{path.name}{PARTIAL_SUFFIX}")


def _name_max(directory: Path) -> int:
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):  # pragma: no cover - non-POSIX
        return 255


def check_writable(path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Check, before any work, that an output may be written to ``path``.

    ``-o`` always names a file: a path that ends with a separator or is an
    existing directory is refused (with a suggestion) rather than guessed
    at, so a typo never writes a file named like a directory.

    Parameters
    ----------
    path : path-like
        The output file.
    overwrite : bool
        Whether an existing file may be replaced.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    CaseError
        ``path`` exists and ``overwrite`` is false, is or names a directory,
        its directory does not exist or is not writable, or its name (or the
        temporary ``.NAME.partial`` beside it) is longer than the file
        system allows.
    """
    text = _usable_text(path, "output")
    path = Path(text)
    if text.endswith(("/", os.sep)) or path.name in ("", ".", ".."):
        raise CaseError(
            f"output {text!r} is a directory; -o names the file to write, e.g. {str(path / 'OUT.nc')!r}"
        )
    parent = path.parent if str(path.parent) else Path(".")
    try:
        if not parent.is_dir():
            raise CaseError(f"output {text!r}: directory {str(parent)!r} does not exist")
        # before any stat of the file itself, which fails with ENAMETOOLONG
        limit = _name_max(parent)
        if len(os.fsencode(partial_path(path).name)) > limit:
            allowed = limit - len(os.fsencode(partial_path(Path("x")).name)) + 1
            raise CaseError(
                f"output {text[:40]!r}...: the file name is {len(os.fsencode(path.name))} bytes long; at most "
                f"{allowed} bytes are allowed here (the file system allows {limit}, and the file is first "
                f"written as '.NAME{PARTIAL_SUFFIX}')"
            )
        if path.is_dir():
            raise CaseError(
                f"output {text!r} is a directory; -o names the file to write, e.g. {str(path / 'OUT.nc')!r}"
            )
        if path.exists() and not path.is_file():
            raise CaseError(f"output {text!r} exists and is not a regular file; give another name")
        if path.exists() and not overwrite:
            raise CaseError(
                f"output file {text!r} already exists; refusing to overwrite it "
                "(pass --overwrite / overwrite=True to replace it)"
            )
    except OSError as err:  # a path component too long, a loop of symbolic links, ...
        raise CaseError(f"output {text[:80]!r}: {err.strerror}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CaseError(f"output {text!r}: directory {str(parent)!r} is not writable")
    return path


def check_directory(path: str | os.PathLike[str], what: str) -> Path:
    """Check, before any work, that an output directory (``-o DIR``) may be created or written into.

    Parameters
    ----------
    path : path-like
        The directory (it may not exist yet: its nearest existing ancestor
        must then be writable).
    what : str
        How the directory was given, for the message (``"sweep output"``, ...).

    Returns
    -------
    Path

    Raises
    ------
    CaseError
        An empty path or one with a NUL byte, a name longer than the file
        system allows, an existing file, or a directory that cannot be
        written (or created).
    """
    text = _usable_text(path, what)
    path = Path(text)
    try:
        existing = path
        while not existing.exists():  # the nearest existing ancestor is where the directory gets created
            parent = existing.parent if str(existing.parent) else Path(".")
            name = os.fsencode(existing.name)
            if len(name) > _name_max(parent):
                raise CaseError(f"{what} {text[:40]!r}...: a name in it is {len(name)} bytes long; the file "
                                f"system allows {_name_max(parent)}")
            if parent == existing:  # pragma: no cover - a root that does not exist
                break
            existing = parent
        if not existing.is_dir():
            target = "is a file" if existing == path else f"lies under the file {str(existing)!r}"
            raise CaseError(f"{what} {text[:80]!r} {target}; give a directory")
    except OSError as err:  # a component too long, a loop of symbolic links, ...
        raise CaseError(f"{what} {text[:80]!r}: {err.strerror}") from None
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == path else f": directory {str(existing)!r}"
        raise CaseError(f"{what} {text[:80]!r}{where} is not writable")
    return path


def make_directory(path: str | os.PathLike[str], what: str) -> Path:
    """:func:`check_directory`, then create the directory (and its parents); a failure is a :class:`CaseError`."""
    path = check_directory(path, what)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # what the access check cannot see: root, read-only mounts, /proc
        raise CaseError(f"{what} {str(path)[:80]!r}: cannot be created ({err.strerror})") from None
    return path


__all__ = ["PARTIAL_SUFFIX", "check_directory", "make_directory", "check_writable", "input_file", "partial_path"]

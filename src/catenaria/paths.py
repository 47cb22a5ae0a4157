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
    path = Path(path)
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
    text = os.fspath(path)
    path = Path(path)
    if text.endswith(("/", os.sep)):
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


__all__ = ["PARTIAL_SUFFIX", "check_writable", "input_file", "partial_path"]

"""Output folders and files written whole or not at all; folders replaced whole: one run per folder.

:func:`staged_file` does the same for one file (a cloud CSV, a scan NPZ, the laser table): it is
written under a temporary name beside the target and renamed onto it only when complete.

:func:`staged_output_folder` is used by every command that writes a folder (``lasersim
episode``, ``experiment``, ``train``). Before the work starts it creates the staging folder
``.NAME.XXXX.partial`` beside the target ``NAME``: that is the writability check, and it
fails for every reason the final rename could (a parent that is a regular file, a read-only
file system, ``/proc``, a dangling symlink). When the block succeeds the staging folder
replaces the target whole (the old folder is renamed aside, the new one renamed in, the old
one deleted; signals are held back over that swap), so the target never holds files of two
runs; a target holding anything but the command's own outputs is refused rather than deleted.
On an error or a termination signal (:mod:`lasersim.signals`) the staging folder and
any parent folder created for it are deleted; the target is left as it was.

Example::

    with staged_output_folder(Path(args.out), outputs={"metrics.json"}) as staging:
        (staging / "metrics.json").write_text(text)
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from lasersim.errors import ConfigError
from lasersim.signals import deferred_signals, raise_if_interrupted


def default_mode(mode: int = 0o666) -> int:
    """``mode`` with the process umask applied: the permissions of an ordinary new file (or 0o777: folder)."""
    umask = os.umask(0)
    os.umask(umask)
    return mode & ~umask


@contextmanager
def staged_file(
    path: str | os.PathLike, *, binary: bool = False, mode: int | None = None,
    check: Callable[[Path], None] | None = None,
) -> Iterator[IO]:
    """Yield a stream to a temporary file beside ``path`` that replaces ``path`` if the block succeeds.

    After the block the stream is closed, ``check`` (if given) is called with the temporary file's
    path, the file gets ``mode`` (default :func:`default_mode`: an ordinary new file's permissions;
    ``tempfile`` makes it private) and is renamed onto ``path``. On any error, ``check``'s included,
    the temporary file is deleted and ``path`` is left as it was.

    Raises:
        OSError: the temporary file cannot be created in ``path``'s folder.
    """
    path = Path(path)
    handle = tempfile.NamedTemporaryFile("wb" if binary else "w", dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".tmp", delete=False, encoding=None if binary else "utf-8")
    try:
        with handle:
            yield handle
        if check is not None:
            check(Path(handle.name))
        os.chmod(handle.name, default_mode() if mode is None else mode)
        raise_if_interrupted()  # a signal whose exception was lost: publish nothing
        os.replace(handle.name, path)
    except BaseException:
        os.unlink(handle.name)
        raise


def _target(out: Path, outputs: Collection[str]) -> Path:
    """The folder to replace: ``out`` with symlinks resolved; checks that it is (or can become) a folder
    and holds nothing but ``outputs`` (so that replacing it whole deletes no one else's files)."""
    if out.is_symlink() and not out.exists():
        raise ConfigError(f"--out {out} is a dangling symlink (to {os.readlink(out)})")
    target = out.resolve()
    if target.exists() and not target.is_dir():
        raise ConfigError(f"--out {out} exists and is not a folder")
    if target.parent == target:
        raise ConfigError(f"--out {out} is the root folder")
    if target.is_dir():
        foreign = sorted(entry.name for entry in target.iterdir() if entry.name not in outputs)
        if foreign:
            raise ConfigError(
                f"--out {out} holds {', '.join(foreign[:3])}{' ...' if len(foreign) > 3 else ''}, which this command "
                f"does not write; the folder is replaced whole, so give a new or empty folder"
            )
    return target


def _make_parents(folder: Path, out: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; return those created, deepest first."""
    missing = []
    while not folder.exists():
        missing.append(folder)
        folder = folder.parent
    created: list[Path] = []
    try:
        for path in reversed(missing):
            path.mkdir()
            created.insert(0, path)
    except OSError as exc:
        _remove(created)
        raise ConfigError(f"--out {out}: cannot create folder {path}: {exc.strerror}") from exc
    return created


def _remove(folders: list[Path]) -> None:
    for path in folders:
        try:
            path.rmdir()
        except OSError:  # no longer empty: someone else wrote there
            return


def _swap(staging: Path, target: Path) -> None:
    """Put ``staging`` in the place of ``target`` (which may exist), old folder deleted after."""
    if not target.exists():
        os.replace(staging, target)
        return
    old = staging.with_suffix(".old")
    os.replace(target, old)
    try:
        os.replace(staging, target)
    except BaseException:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


@contextmanager
def staged_output_folder(out: str | os.PathLike, outputs: Collection[str]) -> Iterator[Path]:
    """Yield a fresh folder beside ``out`` that replaces ``out`` whole if the block succeeds.

    Missing parents of ``out`` are created (and removed again on failure); the staged folder
    gets the permissions of an ordinary new folder (``mkdtemp`` would make it private).

    Args:
        out: The output folder.
        outputs: The names the command writes into it. An existing ``out`` is replaced only if
            it holds nothing else (an older run of the command); ``--out .`` or a folder of the
            user's files is refused, never deleted.

    Raises:
        ConfigError: ``out`` exists and is not a folder or holds other files, is a dangling
            symlink, or cannot be created or written (checked before the block runs).
    """
    out = Path(out)
    target = _target(out, outputs)
    created = _make_parents(target.parent, out)
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    except OSError as exc:
        _remove(created)
        raise ConfigError(f"--out {out} is not writable: {exc.strerror}") from exc
    try:
        staging.chmod(default_mode(0o777))
        yield staging
        raise_if_interrupted()  # a signal whose exception was lost: publish nothing
        with deferred_signals():
            _swap(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        _remove(created)
        raise

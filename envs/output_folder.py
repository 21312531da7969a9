"""An output folder written whole or not at all, shared by ``lasersim episode`` and ``lasersim train``.

:func:`staged_output_folder` hands out a temporary folder beside the target; when the
block succeeds its files are moved into the target (the whole folder in one rename when
the target does not exist yet, else file by file with ``os.replace``), and on an error
the temporary folder is deleted and the target left as it was.

Example::

    with staged_output_folder(Path(args.out)) as staging:
        (staging / "metrics.json").write_text(text)
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lasersim.errors import ConfigError


def _check_folder(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} exists and is not a folder")


def _publish(staging: Path, out: Path) -> None:
    """Move the finished files of ``staging`` into ``out`` (a fresh folder: one rename)."""
    if not out.exists():
        os.replace(staging, out)
        return
    _check_folder(out)
    for item in sorted(staging.iterdir()):
        os.replace(item, out / item.name)
    staging.rmdir()


@contextmanager
def staged_output_folder(out: Path) -> Iterator[Path]:
    """Yield a fresh folder beside ``out`` whose files land in ``out`` only if the block succeeds.

    The parent of ``out`` is created if needed; the staged folder gets the permissions of
    an ordinary new folder (``mkdtemp`` makes it private).

    Raises:
        ConfigError: ``out`` exists and is not a folder (checked before the block runs).
    """
    _check_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    staging.chmod(0o777 & ~umask)
    try:
        yield staging
        _publish(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise

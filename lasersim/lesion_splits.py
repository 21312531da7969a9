"""Lesion splits: ``train`` draws from the generators by seed; ``test`` is the fixed manifest in assets/.

Train lesion ``seed`` comes from ``numpy.random.default_rng([TRAIN_STREAM, seed])``: a generator
picked uniformly from :data:`~lasersim.lesion_generators.GENERATORS`, then its draw. The test
split is :data:`TEST_MANIFEST` (``assets/test_lesions.json``): 24 named lesions, each with its
generator and explicit parameters (a lesion config), drawn once by
``python -m lasersim.lesion_splits --write assets/test_lesions.json`` from the stream
``[TEST_STREAM, TEST_SEED]`` (:data:`TEST_COUNTS` per generator, in that order)
and committed. It is never regenerated silently (the writer refuses an existing file) and
no training or tuning may read it.
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
from pathlib import Path

import numpy as np

import lasersim.blob_lesion  # noqa: F401  (the built-in generators register themselves on import)
import lasersim.bowl_lesion  # noqa: F401
import lasersim.critical_lesion  # noqa: F401
import lasersim.sloped_lesion  # noqa: F401
import lasersim.terraced_lesion  # noqa: F401
from lasersim.errors import ConfigError
from lasersim.lesion import Lesion, lesion_from_config
from lasersim.lesion_generators import sample_config
from lasersim.validation import as_count

SPLIT_GENERATORS = ("bowl", "sloped_margin", "blob", "terraced", "near_critical")
"""The generators of both splits."""
TRAIN_STREAM, TEST_STREAM = 0, 1
"""First SeedSequence entropy word of each split: their streams never meet."""
TEST_SEED = 20261214
"""Seed the test manifest was drawn with."""
TEST_COUNTS = {"bowl": 5, "sloped_margin": 4, "blob": 5, "terraced": 5, "near_critical": 5}
"""Lesions per generator in the test manifest (24)."""
TEST_MANIFEST = Path(__file__).resolve().parent.parent / "assets" / "test_lesions.json"
"""The committed test split."""
SPLITS = ("train", "test")


def _train_draw(seed: int) -> tuple[str, np.random.Generator]:
    """The generator of train lesion ``seed`` and the stream its config is drawn from next.

    Raises:
        ParameterError: ``seed`` is not an integer >= 0.
    """
    rng = np.random.default_rng([TRAIN_STREAM, as_count(seed, "train lesion seed", minimum=0)])
    return SPLIT_GENERATORS[int(rng.integers(len(SPLIT_GENERATORS)))], rng


def train_generator(seed: int) -> str:
    """Return the name of the generator train lesion ``seed`` is drawn from (its family: ``bowl``, ...)."""
    return _train_draw(seed)[0]


def train_config(seed: int) -> dict:
    """Return the config of train lesion ``seed`` (bit for bit per seed; a fresh copy of a draw kept for the last
    :data:`TRAIN_CONFIGS_KEPT` seeds: an env revisiting a lesion does not draw it again).

    Raises:
        ParameterError: ``seed`` is not an integer >= 0.
    """
    return copy.deepcopy(_train_config(as_count(seed, "train lesion seed", minimum=0)))


TRAIN_CONFIGS_KEPT = 256
"""Train lesion configs :func:`train_config` keeps per process (a few kB each)."""


@functools.lru_cache(maxsize=TRAIN_CONFIGS_KEPT)
def _train_config(seed: int) -> dict:
    return sample_config(*_train_draw(seed))


def train_lesion(seed: int) -> Lesion:
    """Return train lesion ``seed``."""
    return lesion_from_config(train_config(seed))


def read_manifest(path=TEST_MANIFEST) -> list[dict]:
    """Return the entries ``{"name", "generator", "lesion"}`` of a lesion manifest (JSON).

    Raises:
        ConfigError: an unreadable file or an entry without those keys.
    """
    try:
        entries = json.loads(Path(path).read_text())["lesions"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"cannot read the lesion manifest {path}: {exc}") from exc
    for entry in entries:
        if not isinstance(entry, dict) or {"name", "generator", "lesion"} - set(entry):
            raise ConfigError(f"lesion manifest {path}: every entry needs name, generator, lesion; got {entry!r}")
    return entries


def split_lesions(split: str, count: int | None = None, seed: int = 0) -> list[tuple[str, Lesion]]:
    """Return (name, lesion) pairs: the whole test manifest, or ``count`` train lesions from ``seed`` on.

    Raises:
        ConfigError: an unknown split, or a count < 1.
    """
    if split == "test":
        return [(entry["name"], lesion_from_config(entry["lesion"])) for entry in read_manifest()]
    if split == "train":
        if count is not None and count < 1:
            raise ConfigError(f"count must be >= 1, got {count}")
        return [(f"train_{s}", train_lesion(s)) for s in range(seed, seed + (count or len(SPLIT_GENERATORS)))]
    raise ConfigError(f"split must be one of {list(SPLITS)}, got {split!r}")


def draw_manifest() -> dict:
    """Draw the test manifest from ``[TEST_STREAM, TEST_SEED]`` (what ``--write`` writes)."""
    rng = np.random.default_rng([TEST_STREAM, TEST_SEED])
    entries = [
        {"name": f"{generator}_{k}", "generator": generator, "lesion": sample_config(generator, rng)}
        for generator, count in TEST_COUNTS.items()
        for k in range(count)
    ]
    return {"_comment": f"lasersim test lesions: drawn once by `python -m lasersim.lesion_splits --write` "
                        f"(stream [{TEST_STREAM}, {TEST_SEED}]); metres, radians. "
                        "Held out: no training or tuning reads it.",
            "lesions": entries}


def main(argv=None) -> int:
    """``python -m lasersim.lesion_splits --write PATH``: write the test manifest; refuses an existing file."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--write", required=True, help="manifest path (must not exist)")
    path = Path(parser.parse_args(argv).write)
    if path.exists():
        raise SystemExit(f"{path} exists: the test split is fixed; delete it deliberately to redraw")
    path.write_text(json.dumps(draw_manifest(), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

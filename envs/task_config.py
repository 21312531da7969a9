"""The options of the one-pulse-per-step ablation task, as one validated config passed once.

:class:`AblationTaskConfig` is what :class:`~lasersim.envs.ablation_task.AblationTask`,
:class:`~lasersim.envs.gym_env.LaserAblationEnv` and :func:`~lasersim.envs.dm_env_task.make_dm_env`
take: the envs pass the user's keyword options to :func:`task_config` once instead of
repeating each argument. Every value is checked by type and range here, so a loose value
(``control_amplitude="no"``, ``overcut_weight=None``, ``patch_size=nan``) is a
:class:`~lasersim.errors.ParameterError` naming the option, not a silent cast.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np

from lasersim.errors import ConfigError, ParameterError

PATCH_SIZE_MAX = 256
"""Largest ``patch_size``: the observation holds 3 n^2 float32 values per step (768 KiB at 256)."""


def _real(value: Any, name: str) -> float:
    """``value`` as a finite float; booleans, None, strings and complex numbers are rejected."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    if not np.isfinite(number):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return number


@dataclass(frozen=True)
class AblationTaskConfig:
    """Reward, action and observation options of the ablation task.

    Attributes:
        overcut_weight: Weight :math:`w \\ge 0` of the over-cut volume in the reward.
        control_amplitude: Whether the action has a third, amplitude component in [0, 1].
        amplitude_min_fraction: :math:`a_{min} \\in (0, 1]`, the amplitude fraction at a = 0.
        patch_size: Lattice nodes per side of the observation patches, 2 to :data:`PATCH_SIZE_MAX`.
        patch_radius: Half-width r of the patches, m (> 0).
        contour_cost: Whether a step computes the paper's contour cost of the fired angle for
            ``info["contour_cost_mm"]`` (False: the key is left out, and a step of the arm-less env
            is about a third cheaper; the reward does not use it).

    Raises:
        ParameterError: a value of the wrong type or out of range (the message names it).
    """

    overcut_weight: float = 5.0
    control_amplitude: bool = False
    amplitude_min_fraction: float = 0.25
    patch_size: int = 9
    patch_radius: float = 2e-3
    contour_cost: bool = True

    def __post_init__(self) -> None:
        weight = _real(self.overcut_weight, "overcut_weight")
        if weight < 0.0:
            raise ParameterError(f"overcut_weight must be >= 0, got {weight}")
        for name in ("control_amplitude", "contour_cost"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ParameterError(f"{name} must be True or False, got {getattr(self, name)!r}")
        fraction = _real(self.amplitude_min_fraction, "amplitude_min_fraction")
        if not 0.0 < fraction <= 1.0:
            raise ParameterError(f"amplitude_min_fraction must be in (0, 1], got {fraction}")
        size = self.patch_size
        if isinstance(size, (bool, np.bool_)) or not isinstance(size, Integral):
            raise ParameterError(f"patch_size must be an integer, got {size!r}")
        if not 2 <= size <= PATCH_SIZE_MAX:
            raise ParameterError(f"patch_size must be in [2, {PATCH_SIZE_MAX}], got {size}")
        radius = _real(self.patch_radius, "patch_radius")
        if radius <= 0.0:
            raise ParameterError(f"patch_radius must be > 0, got {radius}")
        for name, value in (("overcut_weight", weight), ("control_amplitude", bool(self.control_amplitude)),
                            ("amplitude_min_fraction", fraction), ("patch_size", int(size)),
                            ("patch_radius", radius), ("contour_cost", bool(self.contour_cost))):
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict[str, Any]:
        """The options as a JSON-ready dict."""
        return dataclasses.asdict(self)


def options_config(cls: type, config, options: Mapping[str, Any], what: str):
    """Return a ``cls`` (a frozen dataclass of options) from a ``cls``, a mapping or None, ``options`` replaced.

    Raises:
        ConfigError: an unknown option (``what`` names the kind in the message), or a config of another type.
        ParameterError: a bad value.
    """
    if config is None:
        config = cls()
    elif isinstance(config, Mapping):
        options = {**config, **options}
        config = cls()
    elif not isinstance(config, cls):
        raise ConfigError(f"task must be an {cls.__name__} or a mapping, got {type(config).__name__}")
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise ConfigError(f"unknown {what}(s) {unknown}; known: {sorted(known)}")
    return dataclasses.replace(config, **options) if options else config


def task_config(config: AblationTaskConfig | Mapping[str, Any] | None = None, **options: Any) -> AblationTaskConfig:
    """Return an :class:`AblationTaskConfig` from a config or a mapping (None: the defaults), with ``options`` replaced.

    Raises:
        ConfigError: an unknown option, or a config of another type.
        ParameterError: a bad value.
    """
    return options_config(AblationTaskConfig, config, options, "task option")

r"""The options of the resection task (``lasersim/LaserResection-v0``), as one validated config.

:class:`ResectionConfig` is what :class:`~lasersim.envs.resection_task.ResectionTask`, the gym env
and the dm_env env take; :func:`resection_config` builds it from keyword options once. Every value
is checked by type and range, so a loose value is a :class:`~lasersim.errors.ParameterError` naming
the option. Domain randomisation terms are magnitudes (0 switches a term off); ``randomize``
switches them all (None: on for the train split, off for the test split).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from numbers import Integral
from typing import Any

import numpy as np

from lasersim.envs.task_config import _real, options_config
from lasersim.errors import ParameterError

MAP_SIZE_MAX = 128
"""Largest ``map_size``: the observation holds 3 n^2 float32 values per step."""


@dataclass(frozen=True)
class ResectionConfig:
    r"""Reward, episode-end, observation and randomisation options of the resection task (SI units).

    Attributes:
        overcut_weight: :math:`w_h \ge 0`, weight of removed healthy tissue in the reward.
        critical_weight: :math:`w_c \ge 0`, weight of removed critical tissue.
        pulse_cost: Reward cost of every pulse, mm^3 (>= 0).
        completeness_threshold: Terminated when completeness reaches it, in (0, 1].
        terminate_on_critical: Terminated when a critical structure is cut.
        budget_factor: Pulse budget = ``budget_factor`` x (V / V_pulse + lattice sites), > 0 (default 2).
        center_margin: The action's centre box is the lesion's bounding box plus this margin, m (>= 0).
        map_size: Nodes per side of the observation maps, 4 to :data:`MAP_SIZE_MAX`.
        randomize: All randomisation terms on or off; None: on for ``split="train"`` only.
        amplitude_spread: Per-episode amplitude factor drawn from U(1 - a, 1 + a) (default 0.15).
        sigma_spread: Per-episode width factor from U(1 - s, 1 + s) (default 0.10).
        pulse_amplitude_cv: Per-pulse amplitude factor 1 + cv N(0, 1) (default 0.05).
        pointing_sd: Per-pulse centre error, m per axis, normal (default 0.1 mm).
        pointing_angle_sd: Per-pulse angle error, rad per axis, normal (default 0.2 deg).
        registration_range: (low, high) length of the scan's rigid shift, m, uniform, in a
            uniformly drawn direction (default 0.1-0.3 mm; (0, 0) is off).
        contour_cost: Whether each pulse's record computes the paper's contour cost of the fired
            angle (``lasersim resect``'s ``pulses.csv``); False skips it, a tenth of a kinematic
            step, and leaves the records' ``contour_cost_m`` NaN. Observations, rewards, info and
            tissue are the same either way.
    """

    overcut_weight: float = 5.0
    critical_weight: float = 100.0
    pulse_cost: float = 0.01
    completeness_threshold: float = 0.98
    terminate_on_critical: bool = True
    budget_factor: float = 2.0
    center_margin: float = 5e-4
    map_size: int = 32
    randomize: bool | None = None
    amplitude_spread: float = 0.15
    sigma_spread: float = 0.10
    pulse_amplitude_cv: float = 0.05
    pointing_sd: float = 1e-4
    pointing_angle_sd: float = float(np.radians(0.2))
    registration_range: tuple[float, float] = (1e-4, 3e-4)
    contour_cost: bool = True

    def __post_init__(self) -> None:
        def number(name: str, low: float, high: float = np.inf, open_low: bool = False) -> None:
            value = _real(getattr(self, name), name)
            if not (low < value if open_low else low <= value) or value > high:
                raise ParameterError(f"{name} must be in {'(' if open_low else '['}{low}, {high}], got {value}")
            object.__setattr__(self, name, value)

        for name in ("overcut_weight", "critical_weight", "pulse_cost", "center_margin", "pointing_sd",
                     "pointing_angle_sd", "pulse_amplitude_cv"):
            number(name, 0.0)
        number("completeness_threshold", 0.0, 1.0, open_low=True)
        number("budget_factor", 0.0, open_low=True)
        number("amplitude_spread", 0.0, 0.9)
        number("sigma_spread", 0.0, 0.9)
        for name in ("terminate_on_critical", "contour_cost"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ParameterError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.randomize is not None and not isinstance(self.randomize, (bool, np.bool_)):
            raise ParameterError(f"randomize must be True, False or None, got {self.randomize!r}")
        size = self.map_size
        if isinstance(size, (bool, np.bool_)) or not isinstance(size, Integral) or not 4 <= size <= MAP_SIZE_MAX:
            raise ParameterError(f"map_size must be an integer in [4, {MAP_SIZE_MAX}], got {size!r}")
        object.__setattr__(self, "map_size", int(size))
        try:
            low, high = (_real(v, "registration_range") for v in self.registration_range)
        except TypeError as exc:
            raise ParameterError(f"registration_range must be (low, high), got {self.registration_range!r}") from exc
        if not 0.0 <= low <= high:
            raise ParameterError(f"registration_range must have 0 <= low <= high, got {self.registration_range!r}")
        object.__setattr__(self, "registration_range", (low, high))

    def randomized(self, split: str) -> bool:
        """Whether the randomisation is on for episodes of ``split``."""
        return split == "train" if self.randomize is None else bool(self.randomize)

    def to_dict(self) -> dict[str, Any]:
        """The options as a JSON-ready dict."""
        return {key: list(v) if isinstance(v, tuple) else v for key, v in dataclasses.asdict(self).items()}


def resection_config(config: ResectionConfig | Mapping[str, Any] | None = None, **options: Any) -> ResectionConfig:
    """Return a :class:`ResectionConfig` from a config or a mapping (None: the defaults), ``options`` replaced.

    Raises:
        ConfigError: an unknown option, or a config of another type.
        ParameterError: a bad value.
    """
    return options_config(ResectionConfig, config, options, "resection option")

"""Exception hierarchy of lasersim.

Every error that bad input can raise is a :class:`LasersimError`, itself a
:class:`ValueError`, so callers can catch either. The CLI turns them into a
one-line message and exit code 2.
"""


class LasersimError(ValueError):
    """Base class of all lasersim input and configuration errors."""


class ShapeError(LasersimError):
    """An array has the wrong shape or number of dimensions."""


class NonFiniteError(LasersimError):
    """An array or scalar holds NaN or infinity."""


class ParameterError(LasersimError):
    """A parameter is out of its valid range (non-positive sigma, zero-length v0, inverted bounds, ...)."""


class EmptyInputError(LasersimError):
    """A point set, cloud or file holds no data."""


class DegenerateDataError(LasersimError):
    """Data is well formed but carries no information (all points at zero depth, all-target mask, ...)."""


class DataFormatError(LasersimError):
    """A data file does not follow its documented format (columns, header, non-numeric cells)."""


class ConfigError(LasersimError):
    """An episode or environment configuration is invalid (unknown key or policy, target off the tissue)."""


class UnreachablePoseError(LasersimError):
    """The arm cannot reach a requested beam pose; carries the remaining errors."""

    def __init__(self, message: str, position_error_m: float, angle_error_rad: float) -> None:
        super().__init__(message)
        self.position_error_m = position_error_m
        self.angle_error_rad = angle_error_rad

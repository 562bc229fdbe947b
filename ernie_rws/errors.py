"""One exception hierarchy for the package: every error names what was wrong and what is allowed."""

from __future__ import annotations


class ErnieError(Exception):
    """Base class of every error raised on purpose by ernie_rws."""


class RobotDescriptionError(ErnieError, ValueError):
    """A URDF (or a requested robot variant) is malformed or physically invalid.

    Attributes: ``element`` (the URDF element or argument at fault), ``value`` (what it held),
    ``allowed`` (what would have been accepted).
    """

    def __init__(self, element: str, value: object, allowed: str):
        self.element, self.value, self.allowed = element, value, allowed
        super().__init__(f"{element}: got {value!r}; allowed: {allowed}")


class ConfigError(ErnieError, ValueError):
    """A problem configuration field is out of range or inconsistent.

    Attributes: ``field``, ``value``, ``allowed``.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field}={value!r} is not allowed; {allowed}")


class GaitFileError(ErnieError, ValueError):
    """A gait file is missing, broken, or inconsistent with its metadata."""

    def __init__(self, path: object, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"{path}: {reason}")


class SolveError(ErnieError, RuntimeError):
    """Raised on request (``raise_on_failure=True``) when IPOPT did not converge.

    The unconverged result is kept in ``result`` so nothing computed is lost.
    """

    def __init__(self, message: str, result: object = None):
        self.result = result
        super().__init__(message)


class StoreError(ErnieError, RuntimeError):
    """A results store is unreadable or was asked for something it cannot do."""


class SimulationError(ErnieError, RuntimeError):
    """A simulation could not do what was asked (the walk fell before a Poincare section, a bisection's
    undisturbed walk failed); the message says where and why."""

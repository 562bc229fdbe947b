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


class DynamicsError(ErnieError, ValueError):
    """A robot model holds something the CasADi dynamics cannot evaluate (a joint type, say)."""


class CompileError(ErnieError, RuntimeError):
    """The C compiler failed on the generated NLP code (its output is in the message)."""


class PlotError(ErnieError, ValueError):
    """A figure cannot be drawn: ``element`` at fault, its ``value``, what is ``allowed``."""

    def __init__(self, element: str, value: object, allowed: str):
        self.element, self.value, self.allowed = element, value, allowed
        super().__init__(f"{element}: got {value!r}; allowed: {allowed}")


class PlaybackError(ErnieError, ValueError):
    """A gait cannot be drawn or played: ``element`` at fault, its ``value``, what is ``allowed``."""

    def __init__(self, element: str, value: object, allowed: str):
        self.element, self.value, self.allowed = element, value, allowed
        super().__init__(f"{element}: got {value!r}; allowed: {allowed}")


class ClusterError(ErnieError, RuntimeError):
    """A study cannot go on on a Dask cluster: a worker runs another ``ernie-rws`` version, the client
    stopped answering, or the client is gone and the chain was cancelled."""


class ChainError(ErnieError, RuntimeError):
    """Chains raised (a bug, or a worker that died) or points did not reach the store; every point
    that did is kept.

    ``report`` is the :class:`~ernie_rws.studies.execution.runner.RunReport` of the run, ``report.errors`` the chains' tracebacks,
    ``report.n_missing`` the points not stored.
    """

    def __init__(self, report: object):
        self.report = report
        parts = []
        if report.errors:
            first = report.errors[0]
            parts.append(f"{len(report.errors)} of {report.n_chains} chains failed; first, chain {first[0]}:\n{first[1]}")
        if report.n_missing:
            parts.append(f"{report.n_missing} of {report.n_points} points did not reach the store")
        parts.append(f"{report.n_stored} of {report.n_points} points are stored; re-run to resume")
        super().__init__("\n".join(parts))


class SimulationError(ErnieError, RuntimeError):
    """A simulation could not do what was asked (the walk fell before a Poincare section, a bisection's
    undisturbed walk failed); the message says where and why."""

"""Exception hierarchy of nnverify.

Every error raised on purpose by the package derives from :class:`NNVerifyError`.
The concrete classes also derive from the matching built-in exception, so code that
catches ``ValueError`` or ``RuntimeError`` keeps working.
"""

from __future__ import annotations

from typing import NoReturn

__all__ = [
    "CertificateRejected",
    "InvalidInput",
    "NNVerifyError",
    "NotCertified",
    "SolverFailure",
    "Undecided",
    "check_argument",
]


class NNVerifyError(Exception):
    """Root of every exception nnverify raises on purpose."""


class InvalidInput(NNVerifyError, ValueError):
    """The caller's input (file, array, argument) violates the documented format.

    The message names the source (file path or argument name) and the offending entry.
    The CLI turns this into exit code 2.
    """


class SolverFailure(NNVerifyError, RuntimeError):
    """A numerical solver did not return a status that can be trusted (e.g. not OPTIMAL).

    Attributes
    ----------
    status : str or None
        The solver's own status string, when there is one.
    """

    def __init__(self, message: str, *, status: str | None = None) -> None:
        super().__init__(message)
        self.status = status


class NotCertified(NNVerifyError, RuntimeError):
    """No verified answer can be given: a certificate could not be built or failed its exact
    re-verification (the command line reports it as undecided, exit code 3, unless it is a
    :class:`CertificateRejected`)."""


class CertificateRejected(NotCertified):
    """An independent checker rejected a certificate that a construction built, or an internal
    consistency check failed: a defect of nnverify, never a property of the input (SPEC exit
    code 4)."""


class Undecided(NNVerifyError, ArithmeticError):
    """Valid input whose decision cannot be certified exactly (SPEC exit code 3).

    Raised when a sign or zero decision about a transcendental number (e.g. ``sin(1/2)``) is
    needed that no exact method of nnverify settles: the ball enclosure still contains 0 at the
    precision budget and no theorem reduces the zero test to an identity.

    Attributes
    ----------
    reason : str
        Why the decision is open.
    enclosures : list of dict
        Certified enclosures ``{"what": ..., "lower": ..., "upper": ...}`` of the numbers that
        could not be decided (floats rounded outwards).
    """

    def __init__(self, reason: str, *, enclosures: list[dict] | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.enclosures = list(enclosures or [])


def check_argument(condition: bool, message: str, *args: object) -> None:
    """Raise :class:`InvalidInput` with ``message.format(*args)`` unless ``condition`` holds."""
    if not condition:
        _fail(message.format(*args) if args else message)


def _fail(message: str) -> NoReturn:
    raise InvalidInput(message)

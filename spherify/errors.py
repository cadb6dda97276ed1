"""The one base of spherify's exceptions.

Bad input at an API boundary raises :class:`InvalidArgumentError`, which is both a
:class:`SpherifyError` and a ``ValueError`` (so ``except ValueError`` keeps working).
Inside the control loop nothing raises: a step reports its outcome in
``controller.status.code`` (:class:`spherify.controller.StatusCode`).
"""

from __future__ import annotations

__all__ = ["SpherifyError", "InvalidArgumentError", "MissingExtraError", "CliError"]


class SpherifyError(Exception):
    """Base of every exception spherify raises on purpose."""


class InvalidArgumentError(SpherifyError, ValueError):
    """An argument of a public function was wrong (the message names it)."""


class MissingExtraError(SpherifyError, ImportError):
    """A feature needs an optional dependency: the message names the extra to install."""


class CliError(SpherifyError):
    """A mistake in the command line: printed as one line, exit status 2."""

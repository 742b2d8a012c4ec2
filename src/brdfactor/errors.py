"""Exceptions raised by brdfactor.

Every error a *user* can cause (a bad file, a bad spec, bad directions) is a
:class:`BRDFactorError`; the CLI prints those in one line and exits with status 2.
Anything else is a bug and keeps its traceback.
"""
from __future__ import annotations

import os


class BRDFactorError(Exception):
    """Base class of all user-facing errors."""


class InputError(BRDFactorError, ValueError):
    """Bad arguments: wrong shapes, NaN, non-unit directions, bad parameters."""


class SpecError(BRDFactorError, ValueError):
    """A source spec (path, ``PATH#MEMBER`` or ``MODEL:k=v``) that cannot be resolved."""


class FileFormatError(BRDFactorError, ValueError):
    """A file that is not what it claims to be, or is damaged.

    Parameters
    ----------
    path : str or os.PathLike
        The offending file; it is named in the message.
    problem : str
        What is wrong, in words a user can act on.
    """

    def __init__(self, path: str | os.PathLike, problem: str):
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class MissingDependencyError(BRDFactorError, ImportError):
    """An optional dependency (an extra) is not installed."""


class FitError(BRDFactorError, RuntimeError):
    """A factorization that cannot be done with the given data (e.g. no valid sample)."""


class UnknownChoiceError(SpecError, KeyError):
    """An unknown registry name; the message lists the valid choices.

    Also a ``KeyError``, so a :class:`~brdfactor.base.registry.Registry` behaves as a mapping.
    """

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def unknown_choice(kind: str, name: str, valid) -> UnknownChoiceError:
    """Build the error for an unknown registry name, listing the valid choices."""
    valid = sorted(str(v) for v in valid)
    return UnknownChoiceError(f"unknown {kind} {name!r}; valid choices: {', '.join(valid)}")

"""The HMM package's bad-input error: an ``InputError`` (CLI exit 2), also a ``ValueError``."""

from __future__ import annotations

from kinteach.errors import InputError


class HMMInputError(InputError, ValueError):
    """A bad argument or data set given to the HMM functions (a ``ValueError`` too)."""

"""The TOML reader for every Python kinteach supports: ``tomllib`` (3.11+) or ``tomli`` (3.10).

``from kinteach._toml import tomllib`` gives the same module API on both (``loads``, ``load``,
``TOMLDecodeError``); pyproject.toml pulls in tomli only where Python lacks tomllib.
"""

import sys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised by .ci/run's 3.10 smoke job
    import tomli as tomllib

__all__ = ["tomllib"]

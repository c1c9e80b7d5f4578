"""Deprecated alias of ``auvftc.oracle`` (the numpy oracle), kept for one release.

Import ``auvftc.oracle`` instead; importing this module emits a DeprecationWarning.
"""

from __future__ import annotations

import warnings
from typing import Any

from . import oracle as _oracle
from .oracle import *  # noqa: F403
from .oracle import __all__  # noqa: F401

warnings.warn("auvftc.reference is deprecated: import auvftc.oracle instead",
              DeprecationWarning, stacklevel=2)


def __getattr__(name: str) -> Any:
    """The oracle's other (non-``__all__``) names, for code that reached into the module."""
    return getattr(_oracle, name)

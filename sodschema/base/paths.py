"""The one type of a path argument: a ``str`` or anything ``os.fspath`` takes."""

from __future__ import annotations

import os
from typing import Union

__all__ = ["PathLike"]

PathLike = Union[str, "os.PathLike[str]"]
"""A file or folder name as every function of the package takes it: ``str`` or ``Path``."""

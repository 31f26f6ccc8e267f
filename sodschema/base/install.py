"""How the README installs sodschema, so that a hint about a missing package names that command.

The first command of the README, run in a checkout, installs everything the documented
commands need (render and glTF included: Pillow and pygltflib are regular dependencies); only
``sod generate`` (Hypothesis) and the test and fuzzing tools are extras.
"""

from __future__ import annotations

__all__ = ["INSTALL", "install_hint"]

INSTALL = "python3 -m pip install ."
"""The README's install command (run in the checkout)."""


def install_hint(extra: str | None = None) -> str:
    """The command that installs sodschema with ``extra`` (or with its regular dependencies)."""
    return f"python3 -m pip install '.[{extra}]'" if extra else INSTALL

"""A finding of the checks beyond the layout: its severities, its codes and the record of one.

:data:`CODES` is every code with its severity and title (the table of
:mod:`sodschema.semantics.checks` lists them, with what each means); :class:`Finding` is one
thing found, and :func:`finding` makes one of a code, its severity read from the table.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Finding", "finding", "CODES", "SEVERITIES", "NOTES"]

SEVERITIES = ("error", "warning", "info")
"""The severities, most serious first."""

CODES: dict[str, tuple[str, str]] = {
    "H101": ("error", "missing parent"),
    "H102": ("warning", "ambiguous parent"),
    "H103": ("error", "parent cycle"),
    "H104": ("warning", "several roots"),
    "H105": ("warning", "child before parent"),
    "H106": ("error", "no root"),
    "H107": ("error", "mesh name names no mesh"),
    "M201": ("error", "vertex index out of range"),
    "M202": ("error", "texcoord index out of range"),
    "M203": ("error", "end index out of range"),
    "M204": ("warning", "empty mesh"),
    "M205": ("warning", "texture name with path or extension"),
    "M206": ("error", "non-finite mesh data"),
    "M207": ("warning", "polygon of fewer than three corners"),
    "M208": ("warning", "texture table does not follow the meshes"),
    "M209": ("error", "texture list of no entry or more than two"),
    "M210": ("warning", "degenerate face"),
    "L301": ("warning", "lighting material not defined"),
    "L302": ("warning", "lighting material defined twice"),
    "L303": ("warning", "lighting materials do not follow the meshes"),
    "T401": ("warning", "matrix not orthonormal"),
    "T402": ("info", "mirrored matrix"),
    "T403": ("error", "non-finite matrix"),
    "T404": ("info", "16-FLOAT transform of unknown meaning"),
    "E501": ("warning", "unknown node type"),
    "E502": ("warning", "unknown lighting model"),
    "E503": ("warning", "unknown cull type"),
    "E504": ("warning", "unknown texture material"),
    "E505": ("warning", "unknown animation reference type"),
    "A601": ("warning", "animation channel names no node"),
    "A602": ("warning", "animation reference names no node"),
}
"""Every code: its severity and a short title (the table of :mod:`sodschema.semantics.checks`)."""


NOTES: dict[str, str] = {
    "L301": "the game shares lighting materials by name: it may come from another file",
    "M209": "readers of 1.93 read 1 or 2 entries; an untextured mesh has one, with a null name",
}
"""Words added to the findings of a code, where its severity needs a reason."""



@dataclass(frozen=True)
class Finding:
    """One thing :func:`validate` found."""

    severity: str
    """``"error"``, ``"warning"`` or ``"info"``."""
    code: str
    """The stable code (``"H101"``): see :data:`CODES`."""
    message: str
    """What is wrong, in words, with the values involved."""
    path: str
    """The field path it concerns (``nodes[3].parent``); ``""`` for the whole file."""

    def to_dict(self) -> dict:
        """The finding as a JSON-ready dict."""
        return {"severity": self.severity, "code": self.code, "message": self.message, "path": self.path}


def finding(code: str, message: str, path: str) -> Finding:
    """The finding of ``code``: its severity from :data:`CODES`, its note (:data:`NOTES`) added."""
    severity = CODES[code][0] if code in CODES else "warning"  # a code of another schema's hint
    note = NOTES.get(code)
    return Finding(severity, code, f"{message} ({note})" if note else message, path)


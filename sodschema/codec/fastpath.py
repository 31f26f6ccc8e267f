"""Fast paths derived from the schema: generated Python for parse, build and sizeof.

The interpreted schema (:mod:`sodschema.format.schema` run by construct) stays the source of truth.
This module walks that same schema (two walkers, :class:`~sodschema.format.walk.Walker`, a rule per
building block) and writes straight-line Python source for each supported version: it starts
from the version's resolved schema (:func:`~sodschema.format.walk.resolve`: version guards decided,
``ByVersion`` chosen), runs of fixed-size integer and float fields (with the
length of an IDENTIFIER that follows them) become one ``struct`` call, bulk arrays and FLOATs
an index or a slice of a view of the data made once per parse, records are made without their
constructor (their fields set in field order on an object of a plain class of their layout,
which then takes the record's class), and the size of fixed parts is summed ahead of time. No field name, count or byte size
is written here: all come from the schema.

The generated code checks less than construct does, so it is only allowed to *decline*:

* parse declines (raises) on any short read, bad magic, unknown version, unknown case or
  trailing byte, and the codec then runs the interpreted parse, which raises the proper
  ``SodError`` with path and offset (or, if the generated code was merely conservative,
  returns the same result);
* build and sizeof accept only exact types (``type(x) is int``, the exact dtype object, the
  exact record class ...) and decline everything else, so whatever they accept, the
  interpreted path accepts with the same bytes; the rest goes to the interpreted path.

A schema part with no rule here (a construct class added later) is a loud
:class:`~sodschema.format.walk.SchemaError` from :func:`compiled` (or, for a rule only the build
and sizeof generator lacks, from the first build or sizeof, which generates that code), not a
silent slowdown; the vocabulary test checks that every block of the schema has a rule here.

construct's own ``compile()`` is not used: compiled construct code skips checks (short reads,
wrong lengths), and this fallback design is what keeps errors exactly as good. The same
design would hold for any faster code: only the interpreted schema ever raises.

:data:`ENABLED` (``SODSCHEMA_FASTPATH=0`` in the environment) switches the fast paths off.

The generators are in :mod:`sodschema.codec.fastparse` (parse) and :mod:`sodschema.codec.fastbuild`
(build and sizeof), with their shared parts in :mod:`sodschema.codec.fastcode`; this module
runs them and keeps what they make.
"""

from __future__ import annotations

import functools
import os
from typing import Any, Callable

import numpy as np
from construct import ListContainer

from ..format.records import Record, version_in
from ..format.versions import supported
from ..format.walk import Scope, resolve
from .fastbuild import BuildGen
from .fastcode import Declined, Writer
from .fastparse import ParseGen

__all__ = ["ENABLED", "Declined", "FastCodec", "compiled", "parse", "build", "sizeof"]


# --------------------------------------------------------------------------------------------
# the generated module


def _nan_bits(packed: bytes, at: int, value: np.float32) -> bytes:
    """``packed`` with a NaN's own four bytes at ``at``: ``struct`` packs a FLOAT through a
    double, which may change a NaN's payload."""
    return packed[:at] + value.tobytes() + packed[at + 4:]


_GLOBALS = {
    "Declined": Declined,
    "join": b"".join,
    "nan_bits": _nan_bits,
    "ndarray": np.ndarray,
    "float32": np.float32,
    "ListContainer": ListContainer,
    "new": object.__new__,
}


class FastCodec:
    """Generated functions for one version: ``parse`` (for one set of parse options), ``build``
    and ``size``. ``parse`` is generated here; ``build`` and ``size`` on first use, so that a
    command that only reads (``sod info``) does not pay for writing code it never runs.
    ``source`` keeps the generated text of each function made so far, for reading and for tests."""

    def __init__(self, schema: Record, version: str, params: dict[str, Any] | None = None) -> None:
        self.version = version
        self.source: dict[str, str] = {}
        self._schema = resolve(schema, version)
        self._root = {"version": version}
        w = Writer()
        scope = Scope(_root=self._root, _parsing=True, _params=dict(params or {}))
        w.line("p = 0")
        w.line("b = bytearray(d)")  # the arrays' memory: one copy of the data, writable
        w.line("t = d.decode('latin-1')")  # the texts: slices of the data read once as latin-1
        gen = ParseGen(w)
        result = gen.value(self._schema, scope)
        gen.flush()
        gen.declare_views()
        w.line(f"return {result}, p")
        self.parse: Callable[[bytes], tuple[Any, int]] = self._define("parse", "d", w)

    @functools.cached_property
    def build(self) -> Callable[[Any], bytes]:
        return self._writer(sizing=False)

    @functools.cached_property
    def size(self) -> Callable[[Any], int]:
        return self._writer(sizing=True)

    def _writer(self, sizing: bool):
        w = Writer()
        scope = Scope(_root=self._root, _parsing=False, _params={})
        w.line("n = 0" if sizing else "o = []")
        if not sizing:
            w.line("a = o.append")
        gen = BuildGen(w, sizing)
        gen.value(self._schema, "obj", scope)
        gen.flush()
        w.line("return n" if sizing else "return join(o)")
        return self._define("size" if sizing else "build", "obj", w)

    def _define(self, name: str, arg: str, w: Writer):
        source = f"def {name}({arg}):\n" + "\n".join(w.lines) + "\n"
        self.source[name] = source
        namespace = dict(_GLOBALS, **w.consts)
        exec(compile(source, f"<sodschema fast {name} {self.version}>", "exec"), namespace)
        return namespace[name]


ENABLED: bool = os.environ.get("SODSCHEMA_FASTPATH", "1").strip().lower() not in ("0", "no", "off", "false")
"""Whether the codec tries the generated code first. ``SODSCHEMA_FASTPATH=0`` in the
environment (read at import) or ``sodschema.codec.fastpath.ENABLED = False`` at run time makes
every parse, build and sizeof run the interpreted schema only: the escape hatch."""

_CACHE: dict[tuple, tuple[Record, FastCodec | None]] = {}
"""Generated codecs by (schema id, version, options); the schema is kept so its id stays its own."""


def _default_schema() -> Record:
    from ..format.schema import SOD

    return SOD


def compiled(version: Any, schema: Record | None = None, **params: Any) -> FastCodec | None:
    """The generated codec of ``schema`` (default: :data:`sodschema.format.schema.SOD`) for a
    supported version name and parse options, made on first use and then kept; ``None``
    when the version is not supported. A block the generator has no rule for is a
    :class:`~sodschema.format.walk.SchemaError`, raised here (the parse code is generated here,
    build and size on their first use), never a silent slow path."""
    if type(version) is not str:
        return None
    if schema is None:
        schema = _default_schema()
    key = (id(schema), version, *sorted(params.items()))
    try:
        return _CACHE[key][1]
    except KeyError:
        pass
    codec = FastCodec(schema, version, params) if version in supported() else None
    _CACHE[key] = (schema, codec)
    return codec


def parse(data: bytes, schema: Record | None = None, **params: Any):
    """The generated parse of ``data`` (bytes) with parse options ``params`` (``trailing=``);
    raises :class:`Declined` (or any other exception) where it does not take the input."""
    if schema is None:
        schema = _default_schema()
    row = version_in(data, schema)
    codec = compiled(row.name if row is not None else None, schema, **params)
    if codec is None:
        raise Declined
    sod, end = codec.parse(data)
    if end != len(data):
        raise Declined
    return sod


def build(sod, schema: Record | None = None) -> bytes:
    """The generated build of ``sod``; raises :class:`Declined` (or anything) if not taken."""
    codec = compiled(getattr(sod, "version", None), schema, trailing="error")
    if codec is None:
        raise Declined
    return codec.build(sod)


def sizeof(sod, schema: Record | None = None) -> int:
    """The generated size of ``sod``; raises :class:`Declined` (or anything) if not taken."""
    codec = compiled(getattr(sod, "version", None), schema, trailing="error")
    if codec is None:
        raise Declined
    return codec.size(sod)

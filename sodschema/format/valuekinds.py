"""What a leaf block's value is: an integer, a float, raw bytes or text, with what each takes.

A leaf declares the kind of value it holds (``holds``, one of the classes here) and, read
from the construct, the kind with its parameters (``value``: an :class:`Integer` of 2 bytes,
unsigned, little-endian; :class:`Raw` bytes of a length that an earlier field gives ...).
The walkers keep one rule per kind (``Walker.values``), so a new leaf of a kind they know
is its class and its entry in :data:`sodschema.format.walk.BLOCKS`, and no walker changes.

>>> Integer(2).name, Integer(2).high, Integer(3, signed=True).low
('UINT16', 65535, -8388608)
>>> Float(8).name, Float(4).dtype.str
('DOUBLE', '<f4')
>>> Raw().greedy, Raw(6).greedy
(True, False)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Integer", "Float", "Raw", "Text", "VALUE_KINDS", "text_of"]


@dataclass(frozen=True)
class Integer:
    """An integer of ``size`` bytes, signed or not, in ``order`` (``"little"`` or ``"big"``)."""

    size: int
    signed: bool = False
    order: str = "little"

    @property
    def low(self) -> int:
        return -(1 << (8 * self.size - 1)) if self.signed else 0

    @property
    def high(self) -> int:
        return (1 << (8 * self.size - 1)) - 1 if self.signed else (1 << (8 * self.size)) - 1

    @property
    def name(self) -> str:
        """The format's word for it: ``UINT16``, ``INT24``; ``(big-endian)`` where it is."""
        word = f"{'INT' if self.signed else 'UINT'}{8 * self.size}"
        return word if self.order == "little" else f"{word} (big-endian)"


@dataclass(frozen=True)
class Float:
    """An IEEE-754 float of ``size`` bytes (4 or 8), in ``order``, kept bit for bit."""

    size: int = 4
    order: str = "little"

    @property
    def name(self) -> str:
        """The format's word: ``FLOAT`` (4 bytes), ``DOUBLE`` (8)."""
        word = {4: "FLOAT", 8: "DOUBLE"}.get(self.size, f"FLOAT{8 * self.size}")
        return word if self.order == "little" else f"{word} (big-endian)"

    @property
    def dtype(self) -> np.dtype:
        """The numpy type of a value (native order: the value, not its bytes)."""
        return np.dtype(f"<f{self.size}")

    @property
    def bits(self) -> np.dtype:
        """The unsigned integer type of the same size: a value's bit pattern."""
        return np.dtype(f"<u{self.size}")


@dataclass(frozen=True)
class Raw:
    """Raw bytes: ``length`` of them (an int, or an expression of earlier fields), or, with
    ``length`` None, all bytes to the end of the data."""

    length: Any = None

    @property
    def greedy(self) -> bool:
        return self.length is None


@dataclass(frozen=True)
class Text:
    """A ``str`` in ``encoding``: in ``length`` bytes (an int or an expression), NUL-padded,
    or, with ``length`` None, stored with its own length (a ``prefix`` integer before it, where
    there is one); at most ``max_length`` bytes where the block says."""

    encoding: str
    length: Any = None
    max_length: int | None = None
    prefix: Integer | None = None


def text_of(con: Any) -> Text:
    """The :class:`Text` of a leaf of text read from its attributes (``encoding``, and
    ``length`` and ``max_length`` where it has them): the default where a block declares
    ``holds = Text`` and gives no ``value``."""
    return Text(con.encoding, getattr(con, "length", None), getattr(con, "max_length", None))


VALUE_KINDS: tuple[type, ...] = (Integer, Float, Raw, Text)
"""Every kind of value a leaf may hold: a walker that walks leaves has a rule for each."""

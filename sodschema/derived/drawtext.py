"""The draws of text: a leaf of text of any encoding and length (:func:`text_value`: names that
refer to earlier items, unique among their siblings, in the hint's character set) and a file
name of the archives (:func:`entry_name`: no separator, unique without case)."""

from __future__ import annotations


from construct import (
    evaluate,
)
from hypothesis import strategies as st

from ..format import kinds
from ..format.hints import Hint
from ..format.walk import value_of
from .drawarrays import cached, lookup

__all__ = ["text_value", "entry_name"]


def text_value(walk, con, ctx, hint, only, name):
    """A leaf of text (its kind :class:`~sodschema.format.valuekinds.Text`): at most its
    ``length`` bytes (then it holds no NUL, the padding) or its ``max_length``, in its encoding."""
    plausible = walk.hinted(hint)
    if plausible.refers_to:
        choice = _reference(walk, ctx, plausible)
        if choice is not None:
            return choice
    if plausible.values:
        return walk.draw(cached(st.sampled_from, tuple(plausible.values)))
    kind = value_of(con)
    alphabet = plausible.text or _alphabet(kind.encoding)
    longest = walk.sizes.name
    if kind.length is not None:
        alphabet, longest = alphabet.replace("\0", ""), min(longest, evaluate(kind.length, ctx))
    elif kind.max_length is not None:
        longest = min(longest, kind.max_length)
    text = cached(st.text, alphabet=alphabet, min_size=min(plausible.min_length or 0, longest), max_size=longest)
    value = walk.draw(text)
    if plausible.unique and name:
        taken = {_field_of(item, name) for item in (ctx.get("_siblings") or ())}
        value = _unique(value, taken, alphabet, longest)
    return value


def _unique(value: str, taken: set, alphabet: str, longest: int) -> str:
    """``value``, or made different from every name in ``taken`` by a suffix counted in
    ``alphabet``. Not by filtering: Hypothesis draws short, simple names first, so a filter
    would reject most draws of a list of names; a suffix never rejects, and shrinks with the
    name. The name outgrows ``longest`` only when no shorter unique one is left."""
    base, k = value, 0
    while value in taken:
        k += 1
        suffix, n = "", k
        while n:
            n, digit = divmod(n - 1, len(alphabet))
            suffix = alphabet[digit] + suffix
        value = base[: max(longest - len(suffix), 0)] + suffix
    return value


def _reference(walk, ctx, hint: Hint) -> str | None:
    """A value naming an earlier item (``refers_to``), or ``None`` when nothing can be named."""
    assert hint.refers_to is not None
    list_name, field_name = hint.refers_to.split(".", 1)
    items = lookup(ctx, list_name)
    items = () if items is None else items
    names = sorted({_field_of(item, field_name) for item in items} - {""})
    if hint.root:
        if not items:
            return ""  # the first item is the root: no parent
        return _pick(walk, names) if names else None
    if hint.optional:
        return _pick(walk, ["", *names])
    return _pick(walk, names) if names else None


def _pick(walk, options: list[str]) -> str:
    """One of ``options`` by a drawn index. Always one draw, even of one option (where
    ``sampled_from`` draws nothing): removing a referenced item then leaves every later draw
    where it was, so the shrinker can remove it."""
    return options[walk.draw(cached(st.integers, 0, len(options) - 1))]


def _field_of(item, name: str):
    return item[name] if isinstance(item, dict) else getattr(item, name)


def _alphabet(encoding: str) -> str:
    chars = []
    for code in range(256):
        try:
            if chr(code).encode(encoding) == bytes([code]):
                chars.append(chr(code))
        except UnicodeEncodeError:
            pass
    return "".join(chars)


def entry_name(walk, con: kinds.FixedText, ctx, hint, only, name):
    size = evaluate(con.length, ctx)
    plausible = walk.hinted(hint)
    alphabet = plausible.text or "".join(c for c in _alphabet(con.encoding) if c not in con.UNSAFE and c != "\0")
    low = max(1, min(plausible.min_length or 1, size))
    value = walk.draw(cached(st.text, alphabet=alphabet, min_size=low, max_size=max(low, min(size, walk.sizes.name))))
    taken = {".", ".."}
    if plausible.unique and name:
        # unique without case where the hint says so: the game looks entries up by name on Windows
        taken |= {_field_of(item, name).lower() for item in (ctx.get("_siblings") or ())}
    if value.lower() in taken:
        value = _unique(value.lower(), taken, "".join(dict.fromkeys(alphabet.lower())), size)
    return value

"""Stage 7 of the import, the animation: the contract's channels while their glTF animations
still agree with them (exact keys), and every other TRS animation of a node as a matrix (or
scale) channel sampled evenly over its duration; weight animations are dropped with a note."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...base import words
from ...format.model import AnimationChannel, ChannelType
from ..contract import FALLBACK_KEY_SPACING, Key, agrees, compose, decompose, key_times
from ..document import GltfImportError, fail
from .state import ImportState
from .readers import ONE3, UNIT_Q, ZERO3, hint_enum, hint_number, hint_text


def read(st: ImportState) -> None:
    """The file's animation channels."""
    st.gltf_to_name = {o.gltf: o.node.name for o in st.outs if o.gltf is not None}
    st.channels = animations(st)


def animations(st: ImportState) -> list[AnimationChannel]:
    """The contract's channels, each from the glTF animation it names while that still drives
    the channel's node (else from the one animation that drives that node alone: a tool such
    as Blender sorts the animations by name), then the animations no channel took."""
    r = st.doc
    animations = r.items("animations")
    claimed: set[int] = set()
    listed = st.hints.get(Key.ANIMATION_CHANNELS)
    entries = listed if isinstance(listed, list) else []
    made: dict[int, AnimationChannel] = {}
    for k, entry in enumerate(entries):
        channel = listed_channel(st, entry, animations, claimed)
        if channel is not None:
            made[k] = channel
    for k, entry in enumerate(entries):
        if k in made or not isinstance(entry, dict) or entry.get("animation") is None:
            continue
        name = hint_text(entry.get("node"))
        alone = [a for a in range(len(animations)) if a not in claimed and driven(st, a) == {name}]
        if name is not None and len(alone) == 1:
            channel = listed_channel(st, dict(entry, animation=alone[0]), animations, claimed)
            if channel is not None:
                made[k] = channel
    channels: list[AnimationChannel] = []
    for k in range(len(entries)):
        if k in made:
            channels.append(made[k])
        else:
            st.notes.append(f"animation channel {k} of the extras is not readable: skipped")
    for a in chosen(st, [a for a in range(len(animations)) if a not in claimed]):
        channels.extend(sampled(st, a))
    return channels


def chosen(st: ImportState, left: list[int]) -> list[int]:
    """The animations no contract channel took that the import makes channels of. A SOD file
    holds one animation (each node's channel plays at once), so of a file from another tool
    with several (a character's walk, run, idle ...) one is taken: the one asked for by name
    (:attr:`~.state.ImportState.asked_animation`), else the first; a note says which and lists
    the others. Our own export keeps all of its (one per channel); an animation asked for by
    name in such a file is taken alone too."""
    asked = st.asked_animation
    if asked is None and (st.contract is not None or len(left) < 2):
        return left
    names = {a: animation_name(st, a) for a in left}
    if asked is None:
        pick = left[0]
    else:
        found = [a for a in left if names[a] == repr(asked)] or [a for a in left if asked.isdigit() and a == int(asked)]
        if not found:
            listed = ", ".join(names.values()) or "none"
            raise GltfImportError(f"no animation {asked!r} in the file (its animations: {listed})")
        pick = found[0]
    others = [names[a] for a in left if a != pick]
    if others:
        st.notes.append(f"{words.count(len(left), 'animation')}: {names[pick]} imported (a SOD file plays one); "
                        f"not imported: {', '.join(others)} (choose with --animation NAME)")
    return [pick]


def animation_name(st: ImportState, a: int) -> str:
    """An animation in words: its name, else its glTF path."""
    anim = st.doc.items("animations")[a]
    name = anim.get("name") if isinstance(anim, dict) else None
    return repr(name) if isinstance(name, str) and name else f"animations[{a}]"


def driven(st: ImportState, a: int) -> set[str | None]:
    """The names of the nodes animation ``a`` drives (``None`` for one in no scene), read
    without checking (:func:`sampled` checks)."""
    anim = st.doc.items("animations")[a]
    channels = anim.get("channels") if isinstance(anim, dict) else None
    out: set[str | None] = set()
    for ch in channels if isinstance(channels, list) else []:
        target = ch.get("target") if isinstance(ch, dict) else None
        node = target.get("node") if isinstance(target, dict) else None
        if type(node) is int:
            out.add(st.gltf_to_name.get(node))
    return out


def listed_channel(st: ImportState, entry: Any, animations: list, claimed: set[int]) -> AnimationChannel | None:
    if not isinstance(entry, dict):
        return None
    node = hint_text(entry.get("node"))
    period = hint_number(entry.get("period"))
    kind = hint_enum(entry.get("type"), ChannelType)
    if node is None or period is None or kind is None:
        return None
    exact = st.doc.raw_view(entry.get("keys"), "keys")
    a = entry.get("animation")
    width = 12 if kind == ChannelType.MATRIX else 1
    if a is None:  # not in the glTF at all: empty, or for a node of no such name
        if exact is None:
            return AnimationChannel(node=node, period=np.float32(period), channel_type=kind,
                                    keys=np.zeros((0, 4, 3) if width == 12 else 0, "<f4"))
        if len(exact) % (4 * width):
            return None
        keys = np.frombuffer(exact, "<f4").copy()
        return AnimationChannel(node=node, period=np.float32(period), channel_type=kind,
                                keys=keys.reshape(-1, 4, 3) if width == 12 else keys)
    if isinstance(a, bool) or not isinstance(a, int) or not 0 <= a < len(animations) or a in claimed:
        return None
    if driven(st, a) != {node}:  # another node's animation now (a tool reordered them)
        return None
    made = sampled(st, a, exact_hint=(node, period, kind, exact))
    if len(made) != 1:
        return None
    claimed.add(a)
    return made[0]


def sampled(st: ImportState, a: int, exact_hint: tuple | None = None) -> list[AnimationChannel]:
    """One matrix (or scale) channel per node an animation drives, sampled evenly."""
    r = st.doc
    anim = r.item("animations", a)
    aw = f"animations[{a}]"
    samplers = r.get(anim, "samplers", list, aw + ".samplers")
    by_node: dict[int, dict[str, tuple[np.ndarray, np.ndarray, str]]] = {}
    for c, ch in enumerate(r.get(anim, "channels", list, aw + ".channels")):
        cw = f"{aw}.channels[{c}]"
        if not isinstance(ch, dict):
            raise fail(cw, "expected an object")
        target = r.get(ch, "target", dict, cw + ".target")
        path = r.get(target, "path", str, cw + ".target.path")
        if "node" not in target:
            continue
        node = r.index(target, "node", "nodes", cw + ".target.node")
        s = st.doc.get(ch, "sampler", int, cw + ".sampler")
        if not 0 <= s < len(samplers) or not isinstance(samplers[s], dict):
            raise fail(cw + ".sampler", f"samplers[{s}] does not exist")
        if path not in ("translation", "rotation", "scale"):
            st.notes.append(f"{cw}: {path} animation dropped (SOD animates transforms only)")
            continue
        sw = f"{aw}.samplers[{s}]"
        sampler = samplers[s]
        times = r.accessor(r.index(sampler, "input", "accessors", sw + ".input"), sw + ".input").reshape(-1)
        values = r.accessor(r.index(sampler, "output", "accessors", sw + ".output"), sw + ".output")
        interpolation = r.get(sampler, "interpolation", str, sw + ".interpolation", "LINEAR")
        width = 4 if path == "rotation" else 3
        if values.shape[1] != width:
            raise fail(sw + ".output", f"a {path} output must have {width} components")
        per = 3 if interpolation == "CUBICSPLINE" else 1
        if len(values) != per * len(times):
            raise fail(sw + ".output", f"{words.count(len(values), 'value')} for {words.count(len(times), 'key time')}")
        if per == 3:
            values = values[1::3]
        if np.any(np.diff(times) <= 0):
            raise fail(sw + ".input", "key times must increase")
        by_node.setdefault(node, {})[path] = (times.astype(np.float64), values.astype(np.float64), interpolation)
    out: list[AnimationChannel] = []
    for node, paths in by_node.items():
        name = st.gltf_to_name.get(node)
        if name is None:
            st.notes.append(f"{aw}: drives node {node}, which is in no scene: dropped")
            continue
        channel = channel_of(st, node, name, paths, exact_hint, aw)
        if channel is not None:
            st.channel_nodes[id(channel)] = node
            out.append(channel)
    return out


def channel_of(st: ImportState, node: int, name: str, paths: dict, exact_hint: tuple | None, aw: str) -> AnimationChannel | None:
    gn = st.doc.item("nodes", node)
    times_all = [p[0] for p in paths.values()]
    longest = max(times_all, key=len)
    period_glTF = float(max(t[-1] for t in times_all))
    n = max(1, len(longest) - 1)
    scale_only = set(paths) == {"scale"} and all(np.allclose(v[1], v[1][:, :1]) for v in paths.values())
    if exact_hint is not None:
        hint_node, period, kind, exact = exact_hint
        if hint_node != name:
            return None
        hinted_times = key_times(n, period)
        if hinted_times is None:
            hinted_times = (np.arange(n + 1) * FALLBACK_KEY_SPACING).astype("<f4")
        same_times = all(len(t) == n + 1 for t in times_all) and agrees(longest, hinted_times)
        if not same_times:
            period = period_glTF
        if kind == ChannelType.SCALE and scale_only:
            keys = paths["scale"][1][:n, 0].astype("<f4")
            if exact is not None and len(exact) == 4 * n:
                hinted = np.frombuffer(exact, "<f4")
                fixed = np.where(np.isfinite(hinted), hinted, 1.0)
                if agrees(fixed, keys):
                    keys = hinted.copy()
            return AnimationChannel(node=name, period=np.float32(period), channel_type=kind, keys=keys)
        if kind == ChannelType.MATRIX and same_times and set(paths) == {"translation", "rotation", "scale"}:
            t, q, s = (paths[p][1] for p in ("translation", "rotation", "scale"))
            keys = compose(t, q, s)[:n].astype("<f4")
            if exact is not None and len(exact) == 48 * n:
                hinted = np.frombuffer(exact, "<f4").reshape(n, 4, 3)
                if keys_agree(hinted, t, q, s):
                    keys = hinted.copy()
            return AnimationChannel(node=name, period=np.float32(period), keys=keys)
    # sample evenly: n keys over the duration, the closing key (equal to the first) dropped
    period = period_glTF if period_glTF > 0 else n * FALLBACK_KEY_SPACING
    at = np.arange(n) * (period / n)
    base_t = st.doc.numbers(gn, "translation", 3, f"nodes[{node}].translation", ZERO3)
    base_q = st.doc.numbers(gn, "rotation", 4, f"nodes[{node}].rotation", UNIT_Q)
    base_s = st.doc.numbers(gn, "scale", 3, f"nodes[{node}].scale", ONE3)
    def at_keys(path: str, rotation: bool = False) -> np.ndarray:
        times, values, interpolation = paths[path]
        return sample(times, values, interpolation, at, rotation)

    if scale_only:
        keys = at_keys("scale")[:, 0].astype("<f4")
        return AnimationChannel(node=name, period=np.float32(period), channel_type=ChannelType.SCALE, keys=keys)
    t = at_keys("translation") if "translation" in paths else np.tile(base_t, (n, 1))
    q = at_keys("rotation", rotation=True) if "rotation" in paths else np.tile(base_q, (n, 1))
    s = at_keys("scale") if "scale" in paths else np.tile(base_s, (n, 1))
    return AnimationChannel(node=name, period=np.float32(period), keys=compose(t, q, s).astype("<f4"))


def keys_agree(hinted: np.ndarray, t: np.ndarray, q: np.ndarray, s: np.ndarray) -> bool:
    """Whether the export of the exact keys ``hinted`` gives the sampled outputs (closing key included)."""
    if not np.all(np.isfinite(hinted)):
        return False
    keys = np.concatenate([hinted, hinted[:1]]).astype(np.float64)
    ht, hq, hs, _ = decompose(keys)
    continuous(hq)
    return agrees(ht.astype("<f4"), t) and agrees(hq.astype("<f4"), q) and agrees(hs.astype("<f4"), s)


def continuous(q: np.ndarray) -> None:
    """Negate, in place, each quaternion of ``q`` that is on the other side of the one before it
    (as negated so far): a key ``k`` is negated where ``dot(q[k-1], q[k]) < 0``, in order.

    The dot products are taken all at once; one whose sign the rounding of the sum could
    change is taken again with ``np.dot``, one by one, so the signs are those of that loop.
    Negating a quaternion negates its dot products exactly, so each key's sign follows from
    the sign of its product with the original key before it."""
    if len(q) < 2:
        return
    products = q[:-1] * q[1:]
    dots = products.sum(axis=1)
    for unsure in np.flatnonzero(~(np.abs(dots) > 1e-9 * np.abs(products).sum(axis=1))).tolist():
        dots[unsure] = np.dot(q[unsure], q[unsure + 1])
    negated = np.zeros(len(q), bool)
    if (np.abs(dots) > 0).all():  # no 0 nor NaN: a key is negated where the products so far hold an odd number of negative ones
        negated[1:] = np.cumsum(dots < 0) % 2 == 1
    else:  # a product of 0 (or NaN) negates nothing and starts again
        before = False
        for k, d in enumerate(dots.tolist(), 1):
            before = negated[k] = d > 0 if before else d < 0
    q[negated] = -q[negated]


def sample(times: np.ndarray, values: np.ndarray, interpolation: str, at: np.ndarray,
            rotation: bool = False) -> np.ndarray:
    """Values of one sampler at the times ``at`` (clamped at both ends)."""
    if len(times) == 1:
        return np.repeat(values[:1], len(at), axis=0)
    k = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 2)
    if interpolation == "STEP":
        k = np.searchsorted(times, at, side="right") - 1
        return values[np.clip(k, 0, len(values) - 1)]
    w = np.clip((at - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)[:, None]
    a, b = values[k], values[k + 1]
    if rotation:
        b = np.where(np.sum(a * b, axis=1, keepdims=True) < 0, -b, b)
        out = a * (1 - w) + b * w
        return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
    return a * (1 - w) + b * w

"""The export's animation: the file's channels and references, and keyframes as channels.

A channel whose object's keyframes are as the import made them (the same
:func:`~sodschema.blender.fingerprint.action_print`) is written as the file holds it; one whose
keyframes changed is resampled from Blender, each key Blender still holds as the import keyed it
kept exactly. An object keyed in Blender that has no channel gets a matrix channel; channels
and references of deleted nodes leave with them, those of renamed nodes follow the name.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sodschema.format.model import DEFAULT, AnimationChannel, ChannelType
from sodschema.blender.exportpose import Poses, earlier_key_values, inverse
from sodschema.blender.exportstate import ExportState, at_least, key
from sodschema.blender.fingerprint import POSE, action_print, keyed_curves, pose_record
from sodschema.blender.frame import key_values, to_sod_matrix

__all__ = ["Keyframes"]


class Keyframes:
    """The animation channels and references of the written file."""

    def __init__(self, state: ExportState, poses: Poses) -> None:
        self.state = state
        self.poses = poses
        self.scene = state.scene
        self.new_channels: list[AnimationChannel] = []
        """Channels of objects keyed in Blender; kept here where the version has no channels
        (set after the conversion)."""

    def channels(self, objects: list[Any]) -> tuple[list | None, list | None]:
        """The file's animation channels (each resampled from Blender where its keyframes
        changed), then a matrix channel for every object keyed in Blender that has none (kept
        in :attr:`new_channels` where the version has no channels)."""
        stored = self.state.stored
        owned: dict[int, list[int]] = {}
        if stored is not None:
            for o in objects:
                if key(o) in self.state.known and o.sod.channels:
                    owned[key(o)] = [int(c) for c in o.sod.channels.split(",")]
        self.new_channels = []
        for o in objects:
            keyed = keyed_curves(o)
            if not keyed:
                continue
            kinds = {int(stored.animation_channels[c].channel_type) for c in owned.get(key(o), [])
                     if stored is not None and stored.animation_channels is not None and c < len(stored.animation_channels)}
            moving = {path for path, _ in keyed} - {"scale"}
            if ChannelType.MATRIX in kinds or (not moving and ChannelType.SCALE in kinds):
                continue
            channel = AnimationChannel(node=self.state.names[key(o)], channel_type=ChannelType.MATRIX, period=np.float32(0),
                                       keys=np.zeros((0, 4, 3), "<f4"))
            self._resample(o, channel)
            self.new_channels.append(channel)
        if stored is None:
            channels = self.new_channels if self.new_channels and at_least(self.state.version, "1.4") else DEFAULT
            if channels is not DEFAULT:
                self.new_channels = []
            return channels, DEFAULT
        owner: dict[int, Any] = {}
        for o in objects:
            for c in owned.get(key(o), []):
                owner.setdefault(c, o)
        kept_names = {self.state.names[key(o)] for o in objects}
        renamed: dict[str, str] = {}
        gone = set()
        gone.update(self.state.stored_names)
        for o in objects:
            if key(o) in self.state.known:
                old = self.state.stored_names[self.state.known[key(o)]]
                gone.discard(old)
                if self.state.names[key(o)] != old:
                    renamed.setdefault(old, self.state.names[key(o)])
        gone -= kept_names
        channels = None
        if stored.animation_channels is not None:
            channels = []
            for c, channel in enumerate(stored.animation_channels):
                o = owner.get(c)
                if o is None:
                    if channel.node in gone:
                        continue
                    channels.append(channel)
                    continue
                if channel.node != self.state.names[key(o)]:
                    channel.node = self.state.names[key(o)]
                if action_print(o) != o.sod.action_print:
                    self._resample(o, channel)
                channels.append(channel)
            channels += self.new_channels
            self.new_channels = []
        references = None
        if stored.animation_references is not None:
            references = []
            for ref in stored.animation_references:
                if ref.node in gone:
                    continue
                if ref.node in renamed and ref.node not in kept_names:
                    ref.node = renamed[ref.node]
                references.append(ref)
        return channels, references

    def _frames(self, o: Any, channel: AnimationChannel) -> list[float]:
        """The frames to sample ``o``'s keyframes at, as the import spaces a channel's keys (the
        first at the first key, evenly over ``period``); sets ``period``. Keys on the channel's
        own frames keep its period; evenly spaced keys give their spacing; others are sampled at
        every frame from the first key to the last."""
        keyed = keyed_curves(o)
        frames = sorted({float(k.co[0]) for fc in keyed.values() for k in fc.keyframe_points})
        if not frames:
            return []
        fps = self.scene.render.fps / self.scene.render.fps_base
        period = float(channel.period)
        old = len(channel.keys)
        if old and np.isfinite(period) and period > 0:
            own = 1.0 + np.arange(old) * period / old * fps
            if len(frames) == old and np.allclose(frames, own, atol=1e-3):
                return frames
        if len(frames) == 1:
            if not (np.isfinite(period) and period > 0):
                channel.period = np.float32(1.0 / fps)
            return frames
        steps = np.diff(frames)
        if not np.allclose(steps, steps[0], rtol=1e-4, atol=1e-4):
            frames = list(np.arange(frames[0], frames[-1] + 0.5))
            steps = np.ones(1)
        channel.period = np.float32(len(frames) * float(steps[0]) / fps)
        return frames

    def _resample(self, o: Any, channel: AnimationChannel) -> None:
        frames = self._frames(o, channel)
        scale = int(channel.channel_type) == ChannelType.SCALE
        if not frames:  # the keyframes deleted: a channel with no keys, as files have them
            channel.keys = np.zeros(0, "<f4") if scale else np.zeros((0, 4, 3), "<f4")
            return
        action = o.animation_data.action if o.animation_data is not None else None
        curves = {(fc.data_path, fc.array_index): fc for fc in (action.fcurves if action is not None else [])}
        now = pose_record(o)["values"]

        def values_at(frame: float) -> dict[str, list[float]]:
            return {path: [float(curves[(path, a)].evaluate(frame)) if (path, a) in curves else now[path][a]
                           for a in range(size)] for path, size in POSE}

        # a key whose values Blender still holds as the import made them is kept exactly
        stored = np.asarray(channel.keys)
        hinted = len(stored) == len(frames)
        if scale:
            scales = np.array([values_at(f)["scale"][0] for f in frames], dtype="<f4")
            if hinted:
                same = scales.view(np.uint32) == stored.astype("<f4").view(np.uint32)
                scales[same] = stored[same]
            channel.keys = scales
            return
        parent = o.parent if o.parent is not None and key(o.parent) in self.state.exported else None
        above = self.poses.world[key(parent)] if parent is not None else np.eye(4)
        # a key is the node's local transform at that frame; what the node's rest leaves out
        # (a scale baked into its mesh) is left out of the key as well
        after = inverse(self.poses.rest_world(o)) @ self.poses.world[key(o)]
        keys = []
        for k, f in enumerate(frames):
            v = values_at(f)
            held = np.array(v["location"] + v["rotation_quaternion"] + v["scale"], dtype=np.float32)
            if hinted and o.rotation_mode == "QUATERNION" and (
                    np.array_equal(held, key_values(stored[k])) or np.array_equal(held, earlier_key_values(stored[k]))):
                keys.append(np.asarray(stored[k], dtype="<f4"))
                continue
            local = inverse(above) @ self.poses.world_with(o, v) @ after
            keys.append(to_sod_matrix(local).astype("<f4"))
        channel.keys = np.array(keys, dtype="<f4").reshape(-1, 4, 3)


"""Hand-written ``struct`` reader/writer for Storm3D SOD files: the benchmark baseline.

This module is the *baseline* the sodschema benchmarks compare against. It is written
the way community SOD tools are written: one ``struct.unpack_from`` / ``struct.pack``
call per field, per vertex, per texcoord, per face and per matrix. That is deliberate:
no numpy, no bulk arrays, no precompiled layouts. Do not "optimise" it, or the
benchmarks stop measuring what they claim to measure.

    read_sod(data: bytes) -> dict     # nested dicts / lists / tuples of Python values
    write_sod(obj: dict) -> bytes     # counts come from list lengths

Identifiers are kept as ``bytes`` exactly as stored (``str`` is accepted when writing
and encoded as ASCII). Floats go through ``'<f'``, so they become Python floats; a
float32 signalling NaN would come back quiet (acceptable for a baseline: no real file
has one). Supported versions: 1.4 to 1.93; 1.0 and 1.2 raise ``ValueError``.
"""

import struct

MAGICS = (b"Storm3D_SW", b"StarTrekDB")

# Raw uint32 bit patterns of the float32 versions. Positive float bits sort like the
# floats, so comparing bits is exact where comparing widened floats is not.
V1_4, V1_5, V1_6, V1_7, V1_8 = 0x3FB33333, 0x3FC00000, 0x3FCCCCCD, 0x3FD9999A, 0x3FE66666
V1_9, V1_91, V1_92, V1_93 = 0x3FF33333, 0x3FF47AE1, 0x3FF5C28F, 0x3FF70A3D
SUPPORTED = (V1_4, V1_5, V1_6, V1_7, V1_8, V1_9, V1_91, V1_92, V1_93)


def version_bits(version):
    """uint32 bit pattern of a version given as a float (e.g. 1.8 -> 0x3FE66666)."""
    bits = struct.unpack("<I", struct.pack("<f", version))[0]
    if bits not in SUPPORTED:
        raise ValueError("unsupported SOD version %r (bits 0x%08X)" % (version, bits))
    return bits


# --------------------------------------------------------------------------- reading

class _Reader:
    def __init__(self, data):
        self.data = data
        self.pos = 0

    def unpack(self, fmt, size):
        if self.pos + size > len(self.data):
            raise ValueError("truncated SOD file at offset %d" % self.pos)
        values = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return values

    def u8(self):
        return self.unpack("<B", 1)[0]

    def u16(self):
        return self.unpack("<H", 2)[0]

    def u32(self):
        return self.unpack("<I", 4)[0]

    def f32(self):
        return self.unpack("<f", 4)[0]

    def raw(self, n):
        if self.pos + n > len(self.data):
            raise ValueError("truncated SOD file at offset %d" % self.pos)
        b = bytes(self.data[self.pos:self.pos + n])
        self.pos += n
        return b

    def ident(self):
        return self.raw(self.u16())


def _read_mesh(r, v):
    mesh = {}
    if v >= V1_7:
        mesh["texture_material"] = r.ident()
    if v >= V1_93:
        mesh["mesh_flags"] = r.u32()
        ntex = r.u32()
        mesh["textures"] = [(r.ident(), r.u32()) for _ in range(ntex)]
    else:
        mesh["texture"] = r.ident()
    if v >= V1_92:
        mesh["assimilation_texture"] = r.ident()
    if v >= V1_91:
        mesh["unknown"] = r.u16()
    nverts = r.u16()
    ntexcoords = r.u16()
    ngroups = r.u16()
    mesh["vertices"] = [r.unpack("<3f", 12) for _ in range(nverts)]
    mesh["texcoords"] = [r.unpack("<2f", 8) for _ in range(ntexcoords)]
    groups = []
    for _ in range(ngroups):
        nfaces = r.u16()
        material = r.ident()
        faces = [r.unpack("<6H", 12) for _ in range(nfaces)]
        groups.append({"lighting_material": material, "faces": faces})
    mesh["groups"] = groups
    mesh["cull_type"] = r.u8()
    mesh["end"] = [r.u16() for _ in range(r.u16())]
    return mesh


def read_sod(data):
    """Parse a whole SOD file (1.4 to 1.93) into nested dicts and lists."""
    r = _Reader(data)
    magic = r.raw(10)
    if magic not in MAGICS:
        raise ValueError("not a SOD file (magic %r)" % magic)
    (bits,) = r.unpack("<I", 4)
    if bits not in SUPPORTED:
        raise ValueError("unsupported SOD version bits 0x%08X" % bits)
    v = bits
    sod = {"magic": magic, "version": struct.unpack("<f", struct.pack("<I", bits))[0]}

    if v <= V1_6:
        legacy = []
        for _ in range(r.u16()):
            legacy.append({"a": r.ident(), "b": r.ident(), "unknown": r.raw(7)})
        sod["legacy"] = legacy

    materials = []
    for _ in range(r.u16()):
        m = {"name": r.ident()}
        m["ambient"] = r.unpack("<3f", 12)
        m["diffuse"] = r.unpack("<3f", 12)
        m["specular"] = r.unpack("<3f", 12)
        m["specular_power"] = r.f32()
        m["lighting_model"] = r.u8()
        if v >= V1_9:
            m["extra"] = r.u8()
        materials.append(m)
    sod["materials"] = materials

    nodes = []
    for _ in range(r.u16()):
        node = {"type": r.u16(), "name": r.ident(), "parent": r.ident()}
        node["matrix"] = r.unpack("<12f", 48)
        if node["type"] == 1:
            node["mesh"] = _read_mesh(r, v)
        elif node["type"] == 12:
            node["emitter"] = r.ident()
        nodes.append(node)
    sod["nodes"] = nodes

    channels = []
    for _ in range(r.u16()):
        ch = {"node": r.ident()}
        nkeys = r.u16()
        ch["period"] = r.f32()
        ch["type"] = r.u16()
        if ch["type"] == 0:
            ch["keys"] = [r.unpack("<12f", 48) for _ in range(nkeys)]
        elif ch["type"] == 5:
            ch["keys"] = [r.f32() for _ in range(nkeys)]
        else:
            raise ValueError("unknown animation channel type %d" % ch["type"])
        channels.append(ch)
    sod["channels"] = channels

    if v >= V1_6:
        refs = []
        for _ in range(r.u16()):
            ref = {"type": r.u8(), "node": r.ident(), "anim": r.ident()}
            if v >= V1_8:
                ref["playback_offset"] = r.f32()
            refs.append(ref)
        sod["references"] = refs

    if r.pos != len(data):
        raise ValueError("%d trailing bytes after offset %d" % (len(data) - r.pos, r.pos))
    return sod


# --------------------------------------------------------------------------- writing

def _ident(s):
    if isinstance(s, str):
        s = s.encode("ascii")
    return struct.pack("<H", len(s)) + s


def _write_mesh(out, mesh, v):
    if v >= V1_7:
        out.append(_ident(mesh.get("texture_material", b"")))
    if v >= V1_93:
        textures = mesh.get("textures", [])
        out.append(struct.pack("<I", mesh.get("mesh_flags", 0)))
        out.append(struct.pack("<I", len(textures)))
        for name, flags in textures:
            out.append(_ident(name))
            out.append(struct.pack("<I", flags))
    else:
        out.append(_ident(mesh.get("texture", b"")))
    if v >= V1_92:
        out.append(_ident(mesh.get("assimilation_texture", b"")))
    if v >= V1_91:
        out.append(struct.pack("<H", mesh.get("unknown", 0)))
    vertices = mesh.get("vertices", [])
    texcoords = mesh.get("texcoords", [])
    groups = mesh.get("groups", [])
    out.append(struct.pack("<H", len(vertices)))
    out.append(struct.pack("<H", len(texcoords)))
    out.append(struct.pack("<H", len(groups)))
    for x, y, z in vertices:
        out.append(struct.pack("<3f", x, y, z))
    for uv in texcoords:
        out.append(struct.pack("<2f", uv[0], uv[1]))
    for g in groups:
        faces = g.get("faces", [])
        out.append(struct.pack("<H", len(faces)))
        out.append(_ident(g.get("lighting_material", b"")))
        for face in faces:
            out.append(struct.pack("<6H", *face))
    out.append(struct.pack("<B", mesh.get("cull_type", 0)))
    end = mesh.get("end", [])
    out.append(struct.pack("<H", len(end)))
    for index in end:
        out.append(struct.pack("<H", index))


def write_sod(obj):
    """Serialise a dict shaped like read_sod's result. Counts come from list lengths;
    version-specific keys that are missing get neutral defaults (null, 0, [])."""
    v = version_bits(obj["version"])
    magic = obj.get("magic", b"StarTrekDB" if v <= V1_5 else b"Storm3D_SW")
    if magic not in MAGICS:
        raise ValueError("bad magic %r" % magic)
    out = [magic, struct.pack("<I", v)]

    if v <= V1_6:
        legacy = obj.get("legacy", [])
        out.append(struct.pack("<H", len(legacy)))
        for entry in legacy:
            unknown = entry.get("unknown", bytes(7))
            if len(unknown) != 7:
                raise ValueError("legacy entry needs exactly 7 unknown bytes")
            out.append(_ident(entry["a"]))
            out.append(_ident(entry["b"]))
            out.append(unknown)

    materials = obj.get("materials", [])
    out.append(struct.pack("<H", len(materials)))
    for m in materials:
        out.append(_ident(m["name"]))
        out.append(struct.pack("<3f", *m["ambient"]))
        out.append(struct.pack("<3f", *m["diffuse"]))
        out.append(struct.pack("<3f", *m["specular"]))
        out.append(struct.pack("<f", m["specular_power"]))
        out.append(struct.pack("<B", m["lighting_model"]))
        if v >= V1_9:
            out.append(struct.pack("<B", m.get("extra", 0)))

    nodes = obj.get("nodes", [])
    out.append(struct.pack("<H", len(nodes)))
    for node in nodes:
        out.append(struct.pack("<H", node["type"]))
        out.append(_ident(node["name"]))
        out.append(_ident(node.get("parent", b"")))
        out.append(struct.pack("<12f", *node["matrix"]))
        if node["type"] == 1:
            _write_mesh(out, node["mesh"], v)
        elif node["type"] == 12:
            out.append(_ident(node.get("emitter", b"")))

    channels = obj.get("channels", [])
    out.append(struct.pack("<H", len(channels)))
    for ch in channels:
        keys = ch.get("keys", [])
        ctype = ch.get("type", 0)
        out.append(_ident(ch["node"]))
        out.append(struct.pack("<H", len(keys)))
        out.append(struct.pack("<f", ch["period"]))
        out.append(struct.pack("<H", ctype))
        if ctype == 0:
            for key in keys:
                out.append(struct.pack("<12f", *key))
        elif ctype == 5:
            for key in keys:
                out.append(struct.pack("<f", key))
        else:
            raise ValueError("unknown animation channel type %d" % ctype)

    if v >= V1_6:
        refs = obj.get("references", [])
        out.append(struct.pack("<H", len(refs)))
        for ref in refs:
            out.append(struct.pack("<B", ref.get("type", 4)))
            out.append(_ident(ref["node"]))
            out.append(_ident(ref["anim"]))
            if v >= V1_8:
                out.append(struct.pack("<f", ref.get("playback_offset", 0.0)))

    return b"".join(out)

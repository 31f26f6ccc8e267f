"""Stage 6 of the import, the textures: the name of each image a material uses (its file's
base name, made specific to the model where it is generic: :mod:`.names`; in a file from
another tool always beginning with the model's name), its bytes
(``EXT_texture_webp`` preferred where a texture has it) and a note where a picture is larger
than the game's stock textures. :func:`save_textures` writes them as the game's TGA files."""

from __future__ import annotations

import io
import urllib.parse
from pathlib import Path
from typing import Any

import numpy as np

from ...base import words
from ...base.paths import PathLike
from ...base.outputs import atomic_write, path_inside, safe_name
from ...format.schema import MESH
from ..document import GltfImportError, fail
from .names import specific
from .state import GltfImport, ImportState
from .readers import stem

WEBP = "EXT_texture_webp"
MIP_LEVELS = 4
"""Half-size copies written beside each texture (``NAME.1`` to ``NAME.4``), as stock files have."""
LARGEST_STOCK_TEXTURE = 256
"""The longest side of the largest stock texture (measured: Armada's ``Textures/RGB``, 144
files, none above 256 x 256; a test measures it again on the corpus)."""


def read(st: ImportState) -> None:
    """The bytes of every image named (normal textures only where the version made has a bump
    entry), and a note for each picture larger than the stock ones."""
    r = st.doc
    bumps = MESH.has_in("textures", st.asked_version or st.source_version)
    for source, name in st.image_names.items():
        if source not in st.colour_images and not bumps:
            continue
        img = r.item("images", source)
        iw = f"images[{source}]"
        uri = r.get(img, "uri", str, iw + ".uri", None)
        try:
            if uri is not None:
                data = r.resource(uri, iw + ".uri")
            elif "bufferView" in img:
                data = bytes(r.view(r.index(img, "bufferView", "bufferViews", iw + ".bufferView"), iw)[0])
            else:
                data = b""
        except GltfImportError as exc:
            st.notes.append(f"{iw}: image not read ({exc.reason})")
            continue
        if not data or name in st.images:
            continue
        st.images[name] = bytes(data)
        size = picture_size(data)
        if size is not None and max(size) > LARGEST_STOCK_TEXTURE:
            st.notes.append(f"texture {name!r}: {size[0]} x {size[1]}, larger than the game's stock textures "
                            f"(at most {LARGEST_STOCK_TEXTURE} x {LARGEST_STOCK_TEXTURE}); --texture-size "
                            f"{LARGEST_STOCK_TEXTURE} writes it smaller")


def picture_size(data: bytes) -> tuple[int, int] | None:
    """Width and height of an encoded image, or ``None`` where Pillow cannot tell."""
    from PIL import Image

    try:
        with Image.open(io.BytesIO(data)) as image:
            return image.size
    except Exception:  # noqa: BLE001  (Pillow raises many kinds for a broken image)
        return None


def texture_name(st: ImportState, info: Any, where: str, *, bump: bool = False) -> str:
    """The texture name of the image a texture info points at ('' for none), given once per
    image (two images never share a name); ``bump``: a normal texture's."""
    if info is None:
        return ""
    r = st.doc
    if not isinstance(info, dict):
        raise fail(where, "expected an object")
    t = r.index(info, "index", "textures", where + ".index")
    tex = r.item("textures", t)
    tw = f"textures[{t}]"
    extensions = r.get(tex, "extensions", dict, tw + ".extensions", {}) or {}
    source = None
    if WEBP in extensions:
        source = r.index(r.get(extensions, WEBP, dict, f"{tw}.extensions.{WEBP}"), "source", "images",
                         f"{tw}.extensions.{WEBP}.source", None)
    if source is None:
        source = r.index(tex, "source", "images", tw + ".source", None)
    if source is None:
        return ""
    (st.bump_images if bump else st.colour_images).add(source)
    if source in st.image_names:
        return st.image_names[source]
    img = r.item("images", source)
    iw = f"images[{source}]"
    raw = r.get(img, "name", str, iw + ".name", None) or r.get(tex, "name", str, tw + ".name", None)
    uri = r.get(img, "uri", str, iw + ".uri", None)
    if raw is None and uri is not None and not uri.startswith("data:"):
        raw = urllib.parse.unquote(uri)
    name = safe_name(stem(specific(st, stem(raw) if raw else None, "texture", source)))
    if st.contract is None:
        prefix = safe_name(st.model)
        if not name.lower().startswith(prefix.lower()):  # two models' textures never collide in one folder
            name = f"{prefix}_{name}"
        taken, base, n = st.texture_names, name, 1
        while name.lower() in taken:
            n += 1
            name = f"{base}_{n}"
    st.texture_names.add(name.lower())
    st.image_names[source] = name
    return name


# --------------------------------------------------------------------------------------------
# writing the textures


def picture(data: bytes) -> Any:
    """An encoded image (PNG of any depth or palette, JPEG, WebP ...) as a Pillow picture of
    8-bit RGB, or RGBA where it has pixels that are not opaque."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as image:
        image.load()
        if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):  # 16-bit or wider grey: scaled to 8 bits
            values = np.asarray(image, dtype=np.float64)
            top = 65535.0 if image.mode != "F" else max(1.0, float(values.max(initial=1.0)))
            image = Image.fromarray(np.clip(values / top * 255 + 0.5, 0, 255).astype(np.uint8), "L")
        alpha = "A" in image.getbands() or "transparency" in image.info
        rgba = image.convert("RGBA") if alpha else image.convert("RGB")
    if alpha and int(np.asarray(rgba)[:, :, 3].min(initial=255)) == 255:
        rgba = rgba.convert("RGB")  # an alpha channel that is opaque everywhere says nothing
    return rgba


def save_textures(result: GltfImport, folder: PathLike, *, size: int | None = None, force: bool = False) -> list[str]:
    """Write each image of ``result`` as ``NAME.tga`` (24-bit, or 32-bit where it has pixels
    that are not opaque) in ``folder``, with the half-size copies ``NAME.1`` to ``NAME.4``
    (uncompressed TGA). ``size``: the longest side, the picture halved until it fits (as the
    stock copies are). A ``NAME.tga`` already there with a different picture is kept, and an
    error names it, unless ``force``; nothing is written then. Returns the notes (an image
    Pillow cannot read is skipped with a note)."""
    from PIL import Image

    if size is not None and size < 1:
        raise GltfImportError(f"a texture size of {size}: the longest side is at least 1 pixel")
    notes: list[str] = []
    out = Path(folder)
    planned: list[tuple[str, list[bytes]]] = []
    clashes: list[str] = []
    for name, data in result.images.items():
        try:
            image = picture(data)
        except Exception as exc:  # noqa: BLE001  (Pillow raises many kinds for a broken image)
            notes.append(f"texture {name!r}: the image could not be read ({type(exc).__name__}: {exc})")
            continue
        if size is not None and max(image.size) > size:
            was = image.size
            while max(image.size) > size:
                image = image.resize((max(1, image.width // 2), max(1, image.height // 2)), Image.Resampling.LANCZOS)
            notes.append(f"texture {name!r}: {was[0]} x {was[1]} halved to {image.width} x {image.height}")
        levels = []
        for level in range(MIP_LEVELS + 1):
            buffer = io.BytesIO()
            image.save(buffer, format="TGA", compression=None)
            levels.append(buffer.getvalue())
            image = image.resize((max(1, image.width // 2), max(1, image.height // 2)), Image.Resampling.LANCZOS)
        target = path_inside(out, f"{name}.tga") if out.exists() else None
        if target is not None and not force and target.exists() and not same_picture(target, levels[0]):
            clashes.append(str(target))
        planned.append((name, levels))
    if clashes:
        raise GltfImportError(f"{words.count(len(clashes), 'texture')} already there with a different picture "
                              f"(--force replaces): {', '.join(clashes)}")
    out.mkdir(parents=True, exist_ok=True)
    for name, levels in planned:
        for level, encoded in enumerate(levels):
            atomic_write(path_inside(out, f"{name}.tga" if level == 0 else f"{name}.{level}"), encoded)
    return notes


def same_picture(path: Path, encoded: bytes) -> bool:
    """Whether the image file at ``path`` holds the pixels of the TGA bytes ``encoded``."""
    from PIL import Image

    if path.read_bytes() == encoded:
        return True
    try:
        with Image.open(path) as there, Image.open(io.BytesIO(encoded)) as here:
            return there.size == here.size and np.array_equal(np.asarray(there.convert("RGBA")),
                                                               np.asarray(here.convert("RGBA")))
    except Exception:  # noqa: BLE001  (an unreadable file there is a different picture)
        return False

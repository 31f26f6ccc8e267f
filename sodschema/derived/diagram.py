"""The structure diagram ``spec/sod.svg``, drawn from the schema walk (``sodschema.derived.docs.layout``).

Every record of the file is a box listing its fields in the order of the bytes; a field that
holds records (a counted list, the mesh of a mesh node) has an arrow to that record's box.
Boxes stand in columns by nesting depth, each as close to the field that refers to it as the
boxes above it allow. Fields that only some versions have, or only some node types, are
shaded and carry their condition. The SVG is written by hand (no Graphviz), with text widths
estimated for a monospace font, so the output is deterministic: same schema, same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import escape

from construct import Construct, Switch

from .docs import Field, RecordType, condition_text, field_records, layout, type_text
from ..format.walk import unwrap
from ..format.blocks import Count
from ..format.versions import REFERENCE_VERSION

__all__ = ["svg", "Box", "place"]

FONT = "DejaVu Sans Mono, Menlo, Consolas, monospace"
FONT_SIZE = 12
CHAR_W = 7.3  # advance of one character at FONT_SIZE in a monospace font, a little generous
ROW_H = 18
HEAD_H = 24
PAD = 8  # inside a box, left and right of the text
COL_GAP = 70  # between columns, room for the arrows
LANE_EDGE = 14  # the arrows' vertical lanes keep this far from the boxes
BOX_GAP = 16  # between boxes of one column
MARGIN = 20
TITLE_H = 46
LEGEND_ROW = 20

COLOURS = {
    "head": "#2f4f6f",
    "always": "#ffffff",
    "version": "#fff3c4",
    "other": "#dcebfa",
    "count": "#f2f2f2",
    "line": "#44546a",
    "arrow": "#7a4b12",
}
_KIND_WORDS = {
    "always": "in every version",
    "version": "only in some versions (the versions are given)",
    "other": "only for some values of an earlier field (node type; a parse option)",
    "count": "a count (in italics), written from the length of what it counts",
}


@dataclass
class Box:
    """One record's box: where it stands and the y of each field row's middle."""

    record: RecordType
    depth: int
    x: float = 0.0
    y: float = 0.0
    width: float = 0.0
    columns: tuple[int, int, int] = (0, 0, 0)
    """Characters of the three text columns: field name, type, condition."""

    @property
    def height(self) -> float:
        return HEAD_H + ROW_H * len(self.record.fields)

    def row_middle(self, index: int) -> float:
        return self.y + HEAD_H + ROW_H * index + ROW_H / 2


def _kind(f: Field) -> str:
    """The row's shading: a condition shows before being a count (a count is also in italics)."""
    if f.other_conditions:
        return "other"
    if f.versions is not None:
        return "version"
    if isinstance(f.con, Count):
        return "count"
    return "always"


def _type(con: Construct, record: RecordType) -> str:
    inner = unwrap(con)[0]
    if isinstance(inner, Switch):  # the keys of an animation channel: the full wording is in sod.md
        return " | ".join(dict.fromkeys(type_text(case, record) for case in inner.cases.values()))
    return type_text(con, record)


def _cells(f: Field) -> tuple[str, str, str]:
    cond = condition_text(f)
    return f.name, _type(f.con, f.record), cond


def place(records: list[RecordType] | None = None) -> list[Box]:
    """The boxes of every record, in walk order, with their positions."""
    records = layout() if records is None else records
    boxes: dict[int, Box] = {}
    parent_row: dict[int, tuple[Box, int]] = {}
    order: list[Box] = []
    for rt in records:
        if id(rt.con) not in boxes:  # the root, and nothing else: the walk visits children after parents
            boxes[id(rt.con)] = Box(rt, 0)
        box = boxes[id(rt.con)]
        order.append(box)
        for i, f in enumerate(rt.fields):
            for child in field_records(f):
                if id(child) not in boxes:
                    boxes[id(child)] = Box(next(r for r in records if r.con is child), box.depth + 1)
                    parent_row[id(child)] = (box, i)
    changed = True
    while changed:  # a record held at two depths (the mesh: in the mesh list and in nodes) stands right of both
        changed = False
        for box in order:
            for f in box.record.fields:
                for child in field_records(f):
                    if boxes[id(child)].depth <= box.depth:
                        boxes[id(child)].depth = box.depth + 1
                        changed = True
    for box in order:
        cells = [_cells(f) for f in box.record.fields]
        widths = [max([len(c[k]) for c in cells] + [0]) for k in range(3)]
        box.columns = (widths[0], widths[1], widths[2])
        text = sum(widths) + 4 + (2 if widths[2] else 0)
        box.width = max(text, len(box.record.name) + 2) * CHAR_W + 2 * PAD
    depths = max(b.depth for b in order) + 1
    col_w = [max(b.width for b in order if b.depth == d) for d in range(depths)]
    col_x = [MARGIN + sum(col_w[:d]) + COL_GAP * d for d in range(depths)]
    bottom: list[float] = [MARGIN + TITLE_H] * depths
    for box in order:  # parents are placed before their children: walk order
        box.x = col_x[box.depth]
        want = bottom[box.depth]
        if id(box.record.con) in parent_row:
            parent, row = parent_row[id(box.record.con)]
            want = max(want, parent.row_middle(row) - HEAD_H / 2)
        box.y = want
        bottom[box.depth] = box.y + box.height + BOX_GAP
    return order


def _num(v: float) -> str:
    text = f"{v:.1f}"
    return text[:-2] if text.endswith(".0") else text


def _text(x: float, y: float, s: str, **attrs: str) -> str:
    extra = "".join(f' {k.replace("_", "-")}="{v}"' for k, v in attrs.items())
    return f'<text x="{_num(x)}" y="{_num(y)}"{extra}>{escape(s)}</text>'


def _box(box: Box) -> list[str]:
    rt = box.record
    x, y, w = box.x, box.y, box.width
    out = [f'<g id="{rt.snake}">',
           f'<rect x="{_num(x)}" y="{_num(y)}" width="{_num(w)}" height="{_num(box.height)}" rx="4" '
           f'fill="{COLOURS["always"]}" stroke="{COLOURS["line"]}"/>',
           f'<rect x="{_num(x)}" y="{_num(y)}" width="{_num(w)}" height="{HEAD_H}" rx="4" fill="{COLOURS["head"]}"/>',
           _text(x + PAD, y + HEAD_H - 7, rt.name, fill="#ffffff", font_weight="bold")]
    name_w, type_w, _ = box.columns
    for i, f in enumerate(rt.fields):
        ry = y + HEAD_H + ROW_H * i
        kind = _kind(f)
        if kind != "always":
            out.append(f'<rect x="{_num(x + 1)}" y="{_num(ry)}" width="{_num(w - 2)}" height="{ROW_H}" '
                       f'fill="{COLOURS[kind]}"/>')
        if i:
            out.append(f'<line x1="{_num(x)}" y1="{_num(ry)}" x2="{_num(x + w)}" y2="{_num(ry)}" '
                       f'stroke="#d0d6de"/>')
        name, typ, cond = _cells(f)
        base = ry + ROW_H - 5
        style = {"fill": "#555555", "font_style": "italic"} if isinstance(f.con, Count) else {}
        out.append(_text(x + PAD, base, name, **style))
        out.append(_text(x + PAD + (name_w + 2) * CHAR_W, base, typ, fill="#1f3b5a"))
        if cond:
            out.append(_text(x + PAD + (name_w + type_w + 4) * CHAR_W, base, cond, fill="#7a5a00"))
    out.append(f'<rect x="{_num(x)}" y="{_num(y)}" width="{_num(w)}" height="{_num(box.height)}" rx="4" '
               f'fill="none" stroke="{COLOURS["line"]}"/>')
    out.append("</g>")
    return out


def _arrows(boxes: list[Box]) -> list[str]:
    """Right-angled arrows from the field's row to the held record's header.

    The arrows leaving one box run down in separate lanes, the first one furthest right, so
    that (with targets stacked in the same order as the rows) no two of them cross.
    """
    by_con = {id(b.record.con): b for b in boxes}
    out = []
    for box in boxes:
        links = [(i, f, by_con[id(child)]) for i, f in enumerate(box.record.fields) for child in field_records(f)]
        for k, (i, f, target) in enumerate(links):
            x1, y1 = box.x + box.width, box.row_middle(i)
            x2, y2 = target.x - 2, target.y + HEAD_H / 2
            lanes = max(len(links) - 1, 1)
            lane = x1 + LANE_EDGE + (COL_GAP - 2 * LANE_EDGE) * (len(links) - 1 - k) / lanes
            d = (f"M{_num(x1)},{_num(y1)} L{_num(x2)},{_num(y2)}" if abs(y2 - y1) < 0.5 else
                 f"M{_num(x1)},{_num(y1)} L{_num(lane)},{_num(y1)} L{_num(lane)},{_num(y2)} L{_num(x2)},{_num(y2)}")
            out.append(f'<path d="{d}" fill="none" stroke="{COLOURS["arrow"]}" stroke-width="1.5" '
                       f'stroke-linejoin="round" marker-end="url(#arrow)">'
                       f'<title>{escape(f.path)} holds {escape(target.record.name)}</title></path>')
            out.append(f'<circle cx="{_num(x1)}" cy="{_num(y1)}" r="2.5" fill="{COLOURS["arrow"]}"/>')
    return out


def svg(records: list[RecordType] | None = None) -> str:
    """The whole diagram as SVG text."""
    boxes = place(records)
    width = max(b.x + b.width for b in boxes) + MARGIN
    body_bottom = max(b.y + b.height for b in boxes)
    legend_y = body_bottom + 28
    height = legend_y + LEGEND_ROW * (len(_KIND_WORDS) + 1) + MARGIN
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_num(width)}" height="{_num(height)}" '
        f'viewBox="0 0 {_num(width)} {_num(height)}" font-family="{FONT}" font-size="{FONT_SIZE}">',
        "<!-- generated by `sod doc` from sodschema/schema.py; do not edit by hand -->",
        "<title>The structure of a SOD file</title>",
        '<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="8" markerHeight="8" '
        f'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="{COLOURS["arrow"]}"/></marker></defs>',
        f'<rect width="{_num(width)}" height="{_num(height)}" fill="#fbfcfd"/>',
        _text(MARGIN, MARGIN + 16, "The structure of a SOD file (Storm3D Object Definition)",
              font_size="16", font_weight="bold", fill="#1b2a3a"),
        _text(MARGIN, MARGIN + 34, f"Every record, its fields in the order of the bytes; an arrow: the field holds "
              f"that record. Reference version {REFERENCE_VERSION}; the other versions' fields are shaded.",
              fill="#44546a"),
    ]
    out += _arrows(boxes)
    for box in boxes:
        out += _box(box)
    for i, (kind, words) in enumerate(_KIND_WORDS.items()):
        y = legend_y + LEGEND_ROW * i
        out.append(f'<rect x="{MARGIN}" y="{_num(y)}" width="28" height="14" fill="{COLOURS[kind]}" '
                   f'stroke="{COLOURS["line"]}"/>')
        out.append(_text(MARGIN + 36, y + 11, words))
    y = legend_y + LEGEND_ROW * len(_KIND_WORDS)
    out.append(f'<path d="M{MARGIN},{_num(y + 7)} L{MARGIN + 26},{_num(y + 7)}" stroke="{COLOURS["arrow"]}" '
               f'stroke-width="1.5" marker-end="url(#arrow)"/>')
    out.append(_text(MARGIN + 36, y + 11, "holds records of that type (a counted list, or one record)"))
    out.append("</svg>")
    return "\n".join(out) + "\n"

"""spec/ is generated from the schema and committed: it is current, complete and true.

Current: regenerating changes nothing. Complete: walking the schema, every record, field,
enumeration value and version is in the Markdown, and every record and field is in the
diagram. True: the fixed offsets the Markdown states are where the fields are in real files,
and the magic it gives for each version is the one real files of that version carry.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sodschema.cli import main
from sodschema.derived.diagram import place, svg
from sodschema.derived.docs import enumerations, field_records, field_versions, layout, reference_offsets, type_in
from sodschema.format.walk import unwrap
from sodschema.derived.hexview import explain
from sodschema.format.blocks import Items
from sodschema.derived.spec import FILES, FORMATS, generate
from sodschema.format.versions import REFERENCE_VERSION, SUPPORTED, VERSIONS, version_named

from conftest import corpus_files, need

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "spec"
RECORDS = layout()
MARKDOWN = generate(["md"])["sod.md"]


def stale_files(folder: Path) -> list[str]:
    """The generated files that are missing from ``folder`` or differ from what ``sod doc`` writes."""
    out = []
    for name, text in generate().items():
        path = folder / name
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            out.append(name)
    return out


# --------------------------------------------------------------------------------------------
# current


def test_committed_spec_is_current():
    stale = stale_files(SPEC)
    assert not stale, f"spec/ is stale: {', '.join('spec/' + s for s in stale)}; run `sod doc` and commit"


def test_stale_check_names_the_file(tmp_path):
    assert main(["doc", "-o", str(tmp_path)]) == 0
    assert stale_files(tmp_path) == []
    (tmp_path / "sod.svg").write_text(svg().replace("MESH", "MASH"))
    (tmp_path / "sod.md").unlink()
    assert stale_files(tmp_path) == ["sod.md", "sod.svg"]


def test_generation_is_deterministic():
    assert generate() == generate()
    for text in generate().values():
        assert str(REPO) not in text and "/tmp" not in text


# --------------------------------------------------------------------------------------------
# the Markdown is complete


def sections(md: str) -> dict[str, str]:
    """Heading text -> the text up to the next heading of any level."""
    parts = re.split(r"^(#{1,4}) (.+)$", md, flags=re.M)
    return {parts[i + 1]: parts[i + 2] for i in range(1, len(parts) - 2, 3)}


def table_rows(text: str) -> list[list[str]]:
    rows = []
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("|---"):
            rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
    return rows[1:]  # without the header


SECTIONS = sections(MARKDOWN)


@pytest.mark.parametrize("rt", RECORDS, ids=[r.name for r in RECORDS])
def test_markdown_lists_every_field_of_every_record(rt):
    assert rt.name in SECTIONS, f"no section for record {rt.name}"
    rows = table_rows(SECTIONS[rt.name])
    assert [r[1] for r in rows] == [f"`{f.name}`" for f in rt.fields]
    offsets = reference_offsets(rt)
    for f, row in zip(rt.fields, rows):
        offset, _, typ, size, condition, description = row
        assert f.doc and f.doc.replace("|", "\\|") in description, f"{f.path}: description missing"
        assert typ and size and condition
        if REFERENCE_VERSION not in field_versions(f):
            assert offset == "–"
        elif offsets[f.name] is not None:
            assert offset == str(offsets[f.name])
        if f.versions is not None:
            assert condition.startswith(f.versions.describe())


def test_every_enumeration_value_is_listed():
    enums = enumerations(RECORDS)
    assert enums, "the schema has enumerations"
    for enum_type in enums:
        rows = table_rows(SECTIONS[enum_type.__name__])
        assert [(r[0], r[1]) for r in rows] == [(str(int(m)), m.name) for m in enum_type]


def test_version_table_and_matrix():
    rows = {r[0]: r for r in table_rows(SECTIONS["Versions"])}
    assert list(rows) == [v.name for v in VERSIONS]
    for v in VERSIONS:
        row = rows[v.name]
        assert row[1] == f"0x{v.bits:08X}"
        assert row[3] == (f"`{v.magic.decode()}`" if v.magic else "no real file known")
        assert row[5] == ("yes" if v.verified else "**no**")
    matrix = table_rows(SECTIONS["Version matrix"])
    guarded = [f for rt in RECORDS for f in rt.fields if f.versions is not None]
    assert [r[0] for r in matrix] == [f"`{f.path}`" for f in guarded]
    for f, row in zip(guarded, matrix):
        assert row[1:] == ["✓" if v in field_versions(f) else "–" for v in SUPPORTED], f.path


@pytest.mark.parametrize("version", [v for v in SUPPORTED if v != REFERENCE_VERSION])
def test_each_other_version_has_its_differences(version):
    text = SECTIONS[f"Version {version}"]
    row = version_named(version)
    assert ("unverified" in text) == (not row.verified)
    listed = {r[0] for r in table_rows(text)}
    for rt in RECORDS:
        for f in rt.fields:
            differs = (version in field_versions(f)) != (REFERENCE_VERSION in field_versions(f))
            both = {version, REFERENCE_VERSION} <= set(field_versions(f))
            changes = both and type_in(f, version) != type_in(f, REFERENCE_VERSION)  # a ByVersion type
            assert (f"`{f.path}`" in listed) == (differs or changes), f"{f.path} in version {version}"


# --------------------------------------------------------------------------------------------
# the Markdown is true: offsets and magics against real bytes


def _first_starts(spans) -> dict[str, int]:
    """Every path prefix (``nodes``, ``nodes[3]``, ``nodes[3].mesh`` ...) -> its first byte."""
    first: dict[str, int] = {}
    for span in spans:
        for m in re.finditer(r"[.\[]", span.path + "."):
            first.setdefault(span.path[: m.start()], span.start)
    return first


def check_offsets(data: bytes, offsets=reference_offsets) -> int:
    """Assert the Markdown's fixed offsets for every record instance; the number checked."""
    result = explain(data)
    assert result.error is None
    starts = _first_starts(result.spans)
    checked = 0

    def visit(rt, prefix: str) -> None:
        nonlocal checked
        present = [starts[prefix + f.name] for f in rt.fields if prefix + f.name in starts]
        if not present:
            return
        base = min(present)
        for f in rt.fields:
            at = offsets(rt)[f.name]
            where = prefix + f.name
            if at is not None and where in starts:
                assert starts[where] - base == at, f"{where}: at {starts[where] - base} in the record, doc says {at}"
                checked += 1
            for child in field_records(f):
                child_rt = next(r for r in RECORDS if r.con is child)
                if isinstance(unwrap(f.con)[0], Items):
                    i = 0
                    while f"{where}[{i}]" in starts:
                        visit(child_rt, f"{where}[{i}].")
                        i += 1
                else:
                    visit(child_rt, where + ".")

    visit(RECORDS[0], "")
    return checked


def test_offsets_hold_in_the_example_file():
    assert check_offsets((REPO / "examples" / "shuttle.sod").read_bytes()) > 20


def test_offset_check_can_fail():
    def one_off(rt):
        return {k: (v + 1 if v else v) for k, v in reference_offsets(rt).items()}

    with pytest.raises(AssertionError, match="doc says"):
        check_offsets((REPO / "examples" / "shuttle.sod").read_bytes(), one_off)


@pytest.mark.parametrize("corpus_file", [p for p in corpus_files(supported=True)
                                         if p.values[0] is None or p.values[0].version == REFERENCE_VERSION])
def test_offsets_hold_in_real_reference_files(corpus_file):
    corpus_file = need(corpus_file)
    assert check_offsets(corpus_file.read()) > 0


@pytest.mark.parametrize("corpus_file", corpus_files(supported=None))
def test_magic_of_each_version_is_what_real_files_carry(corpus_file):
    corpus_file = need(corpus_file)
    data = corpus_file.read()
    row = version_named(corpus_file.version)
    assert row.magic is not None, f"{corpus_file.name}: a real {row.name} file, but the table says none is known"
    assert data[: len(row.magic)] == row.magic


# --------------------------------------------------------------------------------------------
# the diagram


def test_diagram_shows_every_record_and_field():
    root = ET.fromstring(svg())
    ns = {"s": "http://www.w3.org/2000/svg"}
    groups = {g.get("id"): g for g in root.iter("{http://www.w3.org/2000/svg}g")}
    assert list(groups) == [rt.snake for rt in RECORDS]
    for rt in RECORDS:
        texts = [t.text for t in groups[rt.snake].findall("s:text", ns)]
        assert texts[0] == rt.name
        for f in rt.fields:
            assert f.name in texts, f"{f.path} not drawn"
    arrows = [p for p in root.iter("{http://www.w3.org/2000/svg}path") if p.find("s:title", ns) is not None]
    expected = [f"{f.path} holds {next(r.name for r in RECORDS if r.con is c)}"
                for rt in RECORDS for f in rt.fields for c in field_records(f)]
    assert [p.find("s:title", ns).text for p in arrows] == expected
    assert "MESH" in [e.split(" holds ")[1] for e in expected]


def test_diagram_boxes_do_not_overlap():
    boxes = place()
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            apart = (a.x + a.width <= b.x or b.x + b.width <= a.x
                     or a.y + a.height <= b.y or b.y + b.height <= a.y)
            assert apart, f"{a.record.name} overlaps {b.record.name}"
        for child_box in boxes:
            if any(c is child_box.record.con for f in a.record.fields for c in field_records(f)):
                assert child_box.x > a.x + a.width, "a record stands right of the record holding it"


def test_markdown_links_the_diagram_and_the_kaitai_spec():
    assert "](sod.svg)" in MARKDOWN and "](sod.ksy)" in MARKDOWN
    assert set(generate()) == {name for name, _ in FILES.values()}


# --------------------------------------------------------------------------------------------
# sod doc


def test_sod_doc_writes_each_format(tmp_path, capsys):
    out = tmp_path / "new" / "spec"
    assert main(["doc", "--format", "ksy", "-o", str(out)]) == 0
    assert [p.name for p in out.iterdir()] == ["sod.ksy"]
    assert main(["doc", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(n for n, _ in FILES.values())
    capsys.readouterr()
    assert main(["doc", "-o", str(out)]) == 0
    assert capsys.readouterr().out.count("unchanged") == len(FORMATS)
    for name, text in generate().items():
        assert (out / name).read_text(encoding="utf-8") == text


def test_sod_doc_o_naming_a_documentation_file_is_a_usage_error(tmp_path, capsys):
    assert main(["doc", "--format", "md", "-o", str(tmp_path / "x.md")]) == 2
    assert "names a file, but -o is a folder: it gets sod.md (the files keep" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "docs.svg").mkdir()  # an existing folder is a folder, whatever its name
    assert main(["doc", "--format", "svg", "-o", str(tmp_path / "docs.svg")]) == 0
    assert [p.name for p in (tmp_path / "docs.svg").iterdir()] == ["sod.svg"]
    capsys.readouterr()


def test_sod_doc_check(tmp_path, capsys):
    assert main(["doc", "--check", "-o", str(tmp_path)]) == 1
    assert list(tmp_path.iterdir()) == [], "--check writes nothing"
    assert main(["doc", "-o", str(tmp_path)]) == 0
    assert main(["doc", "--check", "-o", str(tmp_path)]) == 0
    (tmp_path / "sod.md").write_text("old")
    capsys.readouterr()
    assert main(["doc", "--check", "-o", str(tmp_path)]) == 1
    assert "sod.md is not current" in capsys.readouterr().err


def test_sod_doc_reports_an_unwritable_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["doc", "-o", str(blocker)]) == 1
    assert "sod doc:" in capsys.readouterr().err
    assert blocker.read_text() == "x"


def test_docs_show_real_sod_explain_output(monkeypatch, capsys):
    """The README's pasted `sod explain` output is what the command prints today."""
    command = "$ sod explain examples/shuttle.sod --limit 12\n"
    readme = (REPO / "docs" / "format.md").read_text(encoding="utf-8")
    assert command in readme and "spec/sod.md" in readme and "spec/sod.ksy" in readme and "spec/sod.svg" in readme
    pasted = readme.split(command, 1)[1].split("\n```", 1)[0] + "\n"
    monkeypatch.chdir(REPO)
    assert main(command.split()[2:]) == 0
    assert capsys.readouterr().out == pasted, "README's sod explain output is stale: paste it again"

"""Shared fixtures: the real-file corpus, read only through SOD_CORPUS.

Without SOD_CORPUS the corpus tests skip, saying why; with SOD_CORPUS set to a folder that
does not exist (or has no MANIFEST.tsv) they fail, since that is a broken setup, not an
absent one.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Hypothesis in CI: few examples (CI time is shared), the same ones every run, no example
# database, no deadlines (a slow machine is not a bug). HYPOTHESIS_PROFILE=fuzz runs every
# property that does not set its own max_examples 200 times longer, randomly.
settings.register_profile("ci", max_examples=10, deadline=None, database=None, derandomize=True, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("fuzz", deadline=None, max_examples=2000,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

SUPPORTED_CORPUS_VERSIONS = {"1.0", "1.2", "1.4", "1.5", "1.6", "1.7", "1.8", "1.93"}


@dataclass(frozen=True)
class CorpusFile:
    path: Path
    name: str
    version: str
    magic: str
    size: int

    def read(self) -> bytes:
        return self.path.read_bytes()


def corpus_root() -> Path | None:
    value = os.environ.get("SOD_CORPUS")
    return Path(value) if value else None


def _manifest() -> list[CorpusFile] | None:
    root = corpus_root()
    if root is None:
        return None
    manifest = root / "MANIFEST.tsv"
    if not manifest.is_file():
        return []
    with manifest.open(newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    return [CorpusFile(root / r["file"], r["file"], r["version"], r["magic"], int(r["bytes"])) for r in rows]


_FILES = _manifest()


def corpus_files(*, supported: bool | None = True) -> list:
    """pytest params, one per corpus file (ids are the file names); one skipping param if unset."""
    if _FILES is None:
        return [pytest.param(None, marks=pytest.mark.skip(reason="SOD_CORPUS is not set: real-file tests skipped"), id="no-corpus")]
    if not _FILES:
        return [pytest.param(None, id="corpus-missing")]
    chosen = [f for f in _FILES if supported is None or (f.version in SUPPORTED_CORPUS_VERSIONS) == supported]
    return [pytest.param(f, id=f.name) for f in chosen]


def need(corpus_file: CorpusFile | None) -> CorpusFile:
    """Fail loudly when SOD_CORPUS names a folder that is not there."""
    if corpus_file is None:
        pytest.fail(f"SOD_CORPUS={os.environ.get('SOD_CORPUS')!r} has no MANIFEST.tsv (folder missing?)")
    if not corpus_file.path.is_file():
        pytest.fail(f"corpus file missing: {corpus_file.path}")
    return corpus_file


@pytest.fixture
def made_up_version(monkeypatch):
    """Add a supported version of our own to the version table, after the last real one, for
    this test only: what a new version of the format would be, with no real file. The package
    reads the table through one name (``versions.TABLE``), so this is one patch. Returns the
    version's name."""
    import struct

    from sodschema.format import versions

    name = "1.94"
    bits = struct.unpack("<I", struct.pack("<f", float(name)))[0]
    row = versions.Version(name, bits, True, False, "made up by a test; no real file")
    assert bits > versions.TABLE.rows[-1].bits and name not in versions.TABLE
    monkeypatch.setattr(versions, "TABLE", versions.TABLE.with_row(row))
    return name


def missing_tool(why: str) -> None:
    """Skip on a developer's machine; under CI (which installs everything) a missing tool fails."""
    if os.environ.get("CI"):
        pytest.fail(f"{why}; .ci/run should have installed it")
    pytest.skip(why)

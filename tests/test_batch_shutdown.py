"""The batch runner's process pool is shut down the normal way once every file is done."""

from __future__ import annotations

import concurrent.futures.process as process
from pathlib import Path

from sodschema.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_a_pooled_batch_closes_its_pool_without_cancelling(monkeypatch, capsys):
    calls = []
    original = process.ProcessPoolExecutor.shutdown

    def shutdown(self, wait=True, *, cancel_futures=False):
        calls.append((wait, cancel_futures))
        return original(self, wait=wait, cancel_futures=cancel_futures)

    monkeypatch.setattr(process.ProcessPoolExecutor, "shutdown", shutdown)
    files = [str(EXAMPLES / "shuttle.sod"), str(EXAMPLES / "cruiser.sod"), str(EXAMPLES / "shuttle_193.sod")]
    assert main(["validate", "-j", "2", *files]) == 0
    assert calls == [(True, False)]  # an abandoned generator would shut down with (False, True) first

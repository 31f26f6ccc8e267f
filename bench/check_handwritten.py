"""Check the benchmark baseline: write_sod(read_sod(b)) == b for every corpus file 1.4-1.93.

Usage: SOD_CORPUS=/path/to/corpus python3 bench/check_handwritten.py
Exits non-zero on any failure (or if the corpus is missing).
"""

import collections
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from handwritten import read_sod, write_sod  # noqa: E402

UNSUPPORTED = {"1.0", "1.2"}


def main():
    corpus = os.environ.get("SOD_CORPUS")
    if not corpus or not os.path.isfile(os.path.join(corpus, "MANIFEST.tsv")):
        print("SOD_CORPUS must point at a corpus directory with MANIFEST.tsv")
        return 2
    with open(os.path.join(corpus, "MANIFEST.tsv"), newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))

    passed = collections.Counter()
    skipped = collections.Counter()
    failures = []
    for row in rows:
        version = row["version"]
        if version in UNSUPPORTED:
            skipped[version] += 1
            continue
        with open(os.path.join(corpus, row["file"]), "rb") as f:
            data = f.read()
        try:
            out = write_sod(read_sod(data))
        except Exception as exc:  # report every file, not just the first
            failures.append((row["file"], "%s: %s" % (type(exc).__name__, exc)))
            continue
        if out != data:
            diff = next((i for i, (a, b) in enumerate(zip(out, data)) if a != b),
                        min(len(out), len(data)))
            failures.append((row["file"], "round trip differs at byte %d (%d vs %d bytes)"
                             % (diff, len(out), len(data))))
            continue
        passed[version] += 1

    def key(v):
        return tuple(int(p) for p in v.split("."))

    for version in sorted(set(passed) | {v for v in skipped}, key=key):
        if version in skipped:
            print("version %-5s skipped %3d (unsupported)" % (version, skipped[version]))
        else:
            print("version %-5s ok      %3d" % (version, passed[version]))
    for name, reason in failures:
        print("FAIL %s: %s" % (name, reason))
    print("round trip: %d passed, %d failed, %d skipped"
          % (sum(passed.values()), len(failures), sum(skipped.values())))
    return 1 if failures or not passed else 0


if __name__ == "__main__":
    sys.exit(main())

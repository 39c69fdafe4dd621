"""Whether two directories hold the same states and tables, as a resumed run must reproduce an
uninterrupted one: every named .jpk equal line for line (data and header) except the provenance
in its header (it records the command line, which differs by --resume), every other named file
equal byte for byte.
Usage: same_states.py DIR_A DIR_B FILE...   (exit 1 naming the first file that differs)"""
import json, os, sys


def state(path):
    lines = open(path).read().split("\n")
    m = next(i for i, l in enumerate(lines) if l.startswith("meta "))
    meta = json.loads(lines[m][5:])
    meta.pop("provenance", None)
    return lines[:m] + lines[m + 1:], meta


a, b, files = sys.argv[1], sys.argv[2], sys.argv[3:]
for f in files:
    pa, pb = os.path.join(a, f), os.path.join(b, f)
    same = state(pa) == state(pb) if f.endswith(".jpk") else open(pa, "rb").read() == open(pb, "rb").read()
    if not same:
        sys.exit("differs: " + f)

"""docs/python.md's examples run and print what the document shows: every ```python block, in
order, in one scratch directory (a later block reads the files of an earlier one), its output
compared line by line with the ``` block that follows it. The numbers are physics the examples
print (phi, p, Z', the verdict, the virial pressure, K and G, beta and theta of a sweep, the
protocol's sigma_zz and Z), so a change in any of them shows here and the document is kept true.
Lines the document marks as variable ("..." in a line) are compared up to the "..."."""

import contextlib
import io
import os
import re

DOC = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "python.md")


def test_python_md_examples_print_what_the_document_shows(tmp_path, monkeypatch):
    doc = open(DOC).read()
    blocks = re.findall(r"```python\n(.*?)```\n```\n(.*?)```", doc, re.S)
    assert len(blocks) >= 6, "the examples of docs/python.md were not found"
    monkeypatch.chdir(tmp_path)
    for k, (code, expected) in enumerate(blocks):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, "docs/python.md example %d" % (k + 1), "exec"), {})
        got, want = out.getvalue().splitlines(), expected.splitlines()
        assert len(got) == len(want), (k + 1, got, want)
        for g, w in zip(got, want):
            if "..." in w:
                assert g.startswith(w.split("...")[0]), (k + 1, g, w)
            else:
                assert g == w, (k + 1, g, w)

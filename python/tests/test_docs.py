"""The Python examples of docs/PYTHON.md run, in order, in one namespace."""
from __future__ import annotations

import re

import pytest

from conftest import REPO

DOC = REPO / "docs" / "PYTHON.md"


def blocks():
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_doc_has_examples():
    assert len(blocks()) >= 4


@pytest.mark.slow
def test_doc_examples_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__main__"}
    for code in blocks():
        if "matplotlib" in code:
            pytest.importorskip("matplotlib")
        exec(compile(code, str(DOC), "exec"), namespace)
    assert (tmp_path / "paths.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    # the printed output quoted in the doc
    assert "Plan(capt: 6 drones, D_T = 31.5454 m, valid = True, certified = True)" in out
    assert "'min_separation_pair': [8, 11]" in out

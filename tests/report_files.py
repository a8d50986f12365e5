"""Reading a built report's data files as the page does: the index (index.js) names each result's data file (its
scene's, data/<d>.js), which holds one `glconform.registerDetail(n, {...});` line per result of the scene."""

from __future__ import annotations

import json
import re
from pathlib import Path


def registered(path: Path, function: str):
    """The JSON argument of a data file `glconform.<function>(...);` holding one call."""
    text = path.read_text(encoding="utf-8")
    m = re.fullmatch(r"glconform\." + function + r"\((?:\d+,)?(.*)\);\n", text, re.S)
    assert m, text[:200]
    return json.loads(m.group(1))


def details(path: Path) -> dict[int, dict]:
    """Result number -> detail, of every registerDetail line of one data file."""
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.fullmatch(r"glconform\.registerDetail\((\d+),(.*)\);", line)
        assert m, line[:200]
        out[int(m.group(1))] = json.loads(m.group(2))
    return out


def detail_path(files: Path, n: int) -> Path:
    """The data file of result n (files: the report's _report folder), as the index names it."""
    return files / "data" / f"{registered(files / 'index.js', 'registerIndex')['results'][n]['d']}.js"


def result_detail(files: Path, n: int) -> dict:
    """Result n's detail, from the data file the index names."""
    return details(detail_path(files, n))[n]

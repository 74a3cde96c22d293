"""The shape the architecture asks for (HOUSE_STYLE habits 13-15): no function
over 80 lines, no source file over 400 lines. Counted from the syntax tree, so a
violation names the file, the function and its length."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "carrier_landing"
MAX_FUNCTION_LINES = 80
MAX_FILE_LINES = 400


def _sources() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def long_functions(path: Path, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    tree = ast.parse(path.read_text())
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            length = node.end_lineno - node.lineno + 1
            if length > limit:
                found.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({length} lines)")
    return found


def test_no_function_is_longer_than_80_lines():
    found = [f for p in _sources() for f in long_functions(p)]
    assert not found, "\n".join(found)


def test_no_source_file_is_longer_than_400_lines():
    found = [
        f"{p.relative_to(SRC)} ({n} lines)"
        for p in _sources()
        if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES
    ]
    assert not found, "\n".join(found)


def test_the_checks_see_a_long_function(tmp_path):
    """The counter itself: an 81-line function is reported, an 80-line one is not."""
    body = "\n".join(f"    x{i} = {i}" for i in range(79))
    (tmp_path / "m81.py").write_text(f"def f():\n{body}\n    return 0\n")
    (tmp_path / "m80.py").write_text(f"def f():\n{body}\n")
    global SRC
    saved, SRC = SRC, tmp_path
    try:
        assert long_functions(tmp_path / "m81.py") == ["m81.py:1 f (81 lines)"]
        assert long_functions(tmp_path / "m80.py") == []
    finally:
        SRC = saved

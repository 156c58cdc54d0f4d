"""Every Markdown table the project commits is well formed: a table whose
delimiter row has another number of cells than its header is not rendered
as a table at all (CommonMark / GitHub tables)."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FILES = sorted([ROOT / "README.md", *(ROOT / "bench" / "results").glob("*.md")])


def _cells(line):
    """Cells of a table row; an escaped pipe (\\|) stays inside its cell."""
    return len(line.strip().replace("\\|", "").strip("|").split("|"))


def _tables(text):
    """(line number, header, delimiter, body rows) of each pipe table."""
    lines = text.splitlines()
    i = 0
    while i < len(lines) - 1:
        head, delim = lines[i], lines[i + 1]
        if head.lstrip().startswith("|") and set(delim.strip()) <= set("|-: ") \
                and delim.strip().startswith("|") and "-" in delim:
            j = i + 2
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                j += 1
            yield i + 1, head, delim, lines[i + 2:j]
            i = j
        else:
            i += 1


def test_split_cells_and_find_tables():
    text = "x\n| a | b |\n|---|---|\n| 1 | 2 |\n\n| max \\|d\\| |\n|---|\n"
    found = list(_tables(text))
    assert [(n, _cells(h), _cells(d), len(b)) for n, h, d, b in found] == [(2, 2, 2, 1), (6, 1, 1, 0)]


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_every_table_has_matching_rows(path):
    text = path.read_text(encoding="utf-8")
    bad = []
    for line, head, delim, body in _tables(text):
        n = _cells(head)
        if _cells(delim) != n:
            bad.append(f"line {line}: header {n} cells, delimiter {_cells(delim)}")
        bad += [f"line {line + 2 + k}: {_cells(r)} cells, header {n}"
                for k, r in enumerate(body) if _cells(r) != n]
    assert not bad, f"{path.name}: " + "; ".join(bad[:5])

"""bench/order_memory.py on a tiny grid: the schema, both allocators measured
view by view, the huge-page settings recorded.  No timing is asserted."""

import json

import pytest

from tetsprite.bench import order_memory
from tetsprite.sorter.device import opencl_available

pytestmark = pytest.mark.skipif(not opencl_available(), reason="needs an OpenCL device")


def test_order_memory_benchmark_writes_its_report(tmp_path):
    order_memory.main(["--grids", "4", "--views", "3", "--out", str(tmp_path)])
    doc = json.loads((tmp_path / "order_memory.json").read_text())
    assert doc["schema"] == "tetsprite-bench/1" and doc["benchmark"] == "order_memory"
    res = doc["results"]
    assert set(res["thp"]) == {"enabled", "defrag"}
    (row,) = res["rows"]
    assert row["tets"] == 5 * 4 ** 3 and row["order_MiB"] == pytest.approx(4 * 320 / 2 ** 20)
    for name in ("numpy", "mapped"):
        a = row["allocators"][name]
        assert len(a["runs_ms"]) == a["views"] == 3 and a["max_ms"] >= a["median_ms"] > 0
    md = (tmp_path / "order_memory.md").read_text()
    assert "| 4³ | 0.0M |" in md and "| mapped |" in md and "| numpy |" in md


def test_unreadable_huge_page_settings_are_unknown(monkeypatch, tmp_path):
    monkeypatch.setattr(order_memory, "_THP", str(tmp_path / "nowhere") + "/")
    assert order_memory.thp_settings() == {"enabled": "unknown", "defrag": "unknown"}


def test_the_sorter_is_left_on_its_default_allocator(tmp_path, monkeypatch):
    made = []
    real = order_memory.sorter.Sorter

    def keep(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(order_memory.sorter, "Sorter", keep)
    order_memory.measure(3, 1)
    assert made[0].engine.bfs.allocate is order_memory.result_array


def test_no_views_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="--views must be at least 1"):
        order_memory.main(["--grids", "3", "--views", "0", "--out", str(tmp_path)])
    assert not (tmp_path / "order_memory.json").exists()

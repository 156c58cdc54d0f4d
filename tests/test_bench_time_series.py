"""bench/time_series.py on a tiny mesh: the schema, and that only the scalars travel.
No timing is asserted."""

import json

import pytest

from tetsprite.bench import time_series

pytestmark = pytest.mark.gl


def test_time_series_benchmark_writes_its_report(tmp_path):
    assert time_series.main(["--grid", "4", "--steps", "3", "--size", "32", "--out",
                             str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "time_series.json").read_text())
    r = doc["results"]
    assert doc["schema"] == "tetsprite-bench/1" and r["steps"] == 3
    assert r["resident"]["upload_bytes_per_vertex"] == 4.0        # the scalars only
    assert r["reload"]["bytes_per_step"] > 4 * r["resident"]["bytes_per_step"]
    assert "scalars only" in (tmp_path / "time_series.md").read_text()
    assert "| ratio |" in time_series.readme_block(doc, "table")

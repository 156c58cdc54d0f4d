"""The sort and early-termination benchmarks write the one results schema."""

import pytest

from tetsprite.bench import report, sort_throughput, termination


def test_sort_benchmark_results_and_readme_blocks(tmp_path):
    sort_throughput.main(["--grids", "3", "--repeat", "1", "--out", str(tmp_path)])
    doc = report.load(tmp_path / "sort_throughput.json")
    assert doc["benchmark"] == "sort_throughput"
    row = doc["results"]["rows"][0]
    assert row["tets"] == 5 * 27 and set(row["roof_s"]) == {"orient", "successors", "bfs"}
    assert "| 3³ |" in sort_throughput.readme_block(doc, "table")
    assert "roof BFS" in sort_throughput.readme_block(doc, "stages")
    with pytest.raises(KeyError, match="table"):
        sort_throughput.readme_block(doc, "nope")


@pytest.mark.gl
def test_termination_benchmark_results_and_readme_blocks(tmp_path):
    termination.main(["--grid", "4", "--size", "24", "--repeat", "1", "--no-vtk",
                      "--out", str(tmp_path)])
    doc = report.load(tmp_path / "termination.json")
    scenes = doc["results"]["scenes"]
    assert set(scenes) == set(termination.SCENES)
    # early termination may only lose what saturated pixels hide
    for r in scenes.values():
        for name, v in r.items():
            if isinstance(v, dict) and name.startswith("ert_"):
                assert v["max_abs_diff_255"] <= 255.0 / 4096 + 1e-3
    assert "| opaque |" in termination.readme_block(doc, "table")
    assert "| 262144 |" in termination.readme_block(doc, "chunks")


@pytest.mark.opencl
def test_release_cost_benchmark_compares_both_paths(tmp_path):
    from tetsprite.bench import release_cost
    from tetsprite.sorter.device import opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    release_cost.main(["--sizes", "5000", "--back", "20", "--repeat", "1", "--out", str(tmp_path)])
    doc = report.load(tmp_path / "release_cost.json")
    (row,) = doc["results"]["rows"]
    assert row["default_path"] == "host"
    for d in row["drivers"].values():
        assert d["released"] >= 10 and d["same_order"]
        assert d["host"]["runs"] == d["device"]["runs"] == 1
    block = release_cost.readme_block(doc, "table")
    assert block.startswith("| cells |") and "| 5,000 | owners |" in block
    with pytest.raises(KeyError, match="table"):
        release_cost.readme_block(doc, "nope")


def test_results_json_puts_number_arrays_on_one_line_and_reads_back(tmp_path):
    results = {"runs": [0.0123456, 1e-07, -2.5, 3], "nested": [[1, 2], [3.5, 4]],
               "mixed": ["a", 1], "empty": [], "text": "[1,   2]", "nan": [float("nan")],
               "rows": [{"samples": [0.25, 0.5]}]}
    env = report.environment(gl=None, opencl=False)
    jpath, _ = report.write(tmp_path, "probe", results, "body", env)
    text = jpath.read_text()
    assert '"runs": [0.0123456, 1e-07, -2.5, 3]' in text
    assert "[1, 2]" in text and '"samples": [0.25, 0.5]' in text
    assert '"text": "[1,   2]"' in text         # strings untouched
    back = report.load(jpath)["results"]
    assert back["nan"][0] != back["nan"][0]
    del back["nan"], results["nan"]
    assert back == results

"""bench/scale.py on tiny grids: the schema, every stage measured, memory
per tet accounted, the skip of a size that cannot fit.  No timing is asserted."""

import json

import pytest

from tetsprite.bench import scale
from tetsprite.sorter.device import opencl_available

pytestmark = [pytest.mark.gl,
              pytest.mark.skipif(not opencl_available(), reason="needs an OpenCL device")]


def test_scale_benchmark_writes_its_report(tmp_path, monkeypatch):
    monkeypatch.setattr(scale, "available_bytes", lambda: 2 ** 30)
    scale.main(["--tets", "2000,40000,1e12", "--repeat", "3", "--size", "32",
                "--out", str(tmp_path)])
    doc = json.loads((tmp_path / "scale.json").read_text())
    assert doc["schema"] == "tetsprite-bench/1"
    small, mid, huge = doc["results"]["sizes"]
    assert small["tets"] == 5 * small["n"] ** 3 and mid["tets"] > small["tets"]
    for r in (small, mid):
        for stage in ("generate", "mesh", "topology", "sorter", "sort", "frame"):
            assert r["stages"][stage]["s"] > 0
        assert r["stages"]["topology"]["numpy_peak_B_per_tet"] > 0
        assert 0 < r["stages"]["frame_first"]["covered_pixels"] <= 1
        assert r["stages"]["frame_first"]["drawn"] == r["tets"]       # nothing culled
        assert r["topology_B_per_tet"] > 50
        for stage in ("mesh", "topology"):    # short builds: the median of --repeat untraced
            runs = r["stages"][stage]["s_runs"]
            assert len(runs) == 3 and r["stages"][stage]["s"] == sorted(runs)[1]
    assert "GiB available" in huge["skipped"]
    md = (tmp_path / "scale.md").read_text()
    assert "| topology / C sort |" in md and "skipped" in md
    assert "B (" in scale.readme_block(doc, "memory")
    with pytest.raises(KeyError):
        scale.readme_block(doc, "nope")


def test_rows_of_sizes_not_rerun_are_kept_with_their_run(tmp_path, monkeypatch):
    monkeypatch.setattr(scale, "available_bytes", lambda: 2 ** 30)
    scale.main(["--tets", "2000,40000", "--repeat", "1", "--size", "16", "--out", str(tmp_path)])
    first = json.loads((tmp_path / "scale.json").read_text())
    scale.main(["--tets", "2000", "--repeat", "1", "--size", "16", "--out", str(tmp_path),
                "--keep"])
    doc = json.loads((tmp_path / "scale.json").read_text())
    small, mid = doc["results"]["sizes"]
    assert "run" not in small and mid["run"]["commit"] == (first["environment"]["commit"]
                                                           or "?")[:10]
    assert mid["stages"] == first["results"]["sizes"][1]["stages"]
    for stage in ("mesh", "topology"):          # timed untraced, the traced time kept beside
        assert small["stages"][stage]["s_traced"] > 0
    md = (tmp_path / "scale.md").read_text()
    assert "† |" not in md.splitlines()[0] and "0M † |" in md and "measured in an earlier run" in md


def test_a_slow_build_is_timed_once(tmp_path, monkeypatch):
    monkeypatch.setattr(scale, "available_bytes", lambda: 2 ** 30)
    monkeypatch.setattr(scale, "_REPEAT_UNDER_S", 0.0)      # every build counts as slow
    scale.main(["--tets", "2000", "--repeat", "3", "--size", "16", "--out", str(tmp_path)])
    doc = json.loads((tmp_path / "scale.json").read_text())
    stages = doc["results"]["sizes"][0]["stages"]
    for stage in ("mesh", "topology"):
        assert stages[stage]["s_runs"] == [stages[stage]["s"]]
    assert "stopping after the first that takes 0 s or more" in (tmp_path / "scale.md").read_text()

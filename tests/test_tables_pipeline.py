"""Chapter 10's tables (:mod:`companion.book.tables.pipeline`): the cache's costs and the
build's floating-point code paths (the budgets' table is read in tests/test_plotting.py)."""

from companion.book.tables import pipeline as pipeline_tables


def test_the_cache_costs_per_stage():
    inventory = [{"stage": "experts", "folder": "a", "build_seconds": 100.4, "megabytes": 2.5, "machine": "m1"},
                 {"stage": "experts", "folder": "b", "build_seconds": 20.0, "megabytes": 0.5, "machine": "m2"},
                 {"stage": "bandit", "folder": "c", "build_seconds": 0.34, "megabytes": 0.05, "machine": "m1"}]
    frame = pipeline_tables.costs_frame(inventory)
    assert list(frame.index) == ["experts", "bandit"]   # in the inventory's order
    assert frame.loc["experts"].tolist() == [2, "120", "3 MB", "m1; m2"]
    assert frame.loc["bandit"].tolist() == [1, "0.3", "51.2 KB", "m1"]   # under a second, under 0.1 MB


def test_the_fingerprint_one_code_path_per_row():
    frame = pipeline_tables.fingerprint_frame({"torch": "2.3.1", "mkl_cbwr": "COMPATIBLE", "cpu": "x"})
    assert list(frame.columns) == ["this build"]
    assert frame["this build"].to_dict() == {"PyTorch": "2.3.1", "MKL branch (MKL_CBWR)": "COMPATIBLE", "cpu": "x"}

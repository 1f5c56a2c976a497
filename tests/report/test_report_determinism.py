"""Two identical runs write byte-identical folders: report.html (Bokeh's ids from a seed, no timestamp) and
the manifest that lists it included."""

from __future__ import annotations

import os

import pytest

pytest.importorskip("bokeh")


def _files(folder):
    out = {}
    for root, _dirs, files in os.walk(folder):
        for f in files:
            full = os.path.join(root, f)
            with open(full, "rb") as fh:
                out[os.path.relpath(full, folder)] = fh.read()
    return out


def test_two_identical_simulate_runs_write_byte_identical_folders(tmp_path):
    from dobtsmc.runner import simulate_to_folder

    sets = ["sim.t_end=1.5", "metrics.window=[0.5, 1.5]"]
    for name in ("a", "b"):  # in one process: Bokeh's id counter has moved on between the two
        simulate_to_folder("numerical", sets=sets, out=str(tmp_path / name))
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert set(a) == set(b) and {"report.html", ".dobtsmc.json", "metrics.json", "comparison.png"} <= set(a)
    assert [f for f in a if a[f] != b[f]] == []


def test_a_report_written_twice_is_the_same_and_has_no_timestamp(tmp_path):
    import re
    import time

    from dobtsmc.plotting.html.tune import write_tune_report

    rows = [{"number": i, "state": "COMPLETE", "value": v, "feasible": True} for i, v in enumerate([3.0, 2.0, 1.0])]
    score = {"value": 1.0, "objective": 1.0, "feasible": True, "terms": {"q(x)": 1.0}, "constraints": {}}
    paths = [tmp_path / "1.html", tmp_path / "2.html"]
    for p in paths:
        write_tune_report("demo", rows, ("-", {}), (score, score), [["L", "1", "2", "2 in [1, 3]"]], str(p))
        time.sleep(1.1)  # a timestamp, if any, would differ
    one, two = (p.read_bytes() for p in paths)
    assert one == two
    year = time.strftime("%Y")
    body = one.decode().split("</head>", 1)[1]  # BokehJS itself (in the head) mentions dates in its code
    assert not re.search(rf"{year}-\d\d-\d\d", body)

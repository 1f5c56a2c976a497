"""report/sensor_table.py: the EHA sensor-set table (docs/sensing.md, "Sensor sets").

The statistics and the formatting are checked on hand-made result columns (values worked out
here, not by the module); one end-to-end run of a row checks the deployed full-state figures
against the measurement made outside the project (median / worst 0.076 / 0.114 mm).
"""

import where  # tests/where.py: the tests folder and the repository
import pytest

from dobtsmc.errors import ConfigError
from dobtsmc.report.sensor_table import (
    BASE_SETS,
    DEFAULT_ROWS,
    Row,
    main,
    read_rows,
    row_stats,
    row_study,
    table_markdown,
)


def _cols():
    # five runs: x1 half-widths 0.1, 0.2, 0.4, 0.05 mm (ok) and one failed run (its numbers must be ignored)
    x1 = [0.1e-3, 0.2e-3, 0.4e-3, 0.05e-3, 9.0]
    return {
        "status": ["ok", "ok", "ok", "ok", "failed"],
        "x1_band_lo": [-v for v in x1],
        "x1_band_hi": [0.5 * v for v in x1],
        "x2_band_lo": [-1e-3, -2e-3, -3e-3, -4e-3, -1.0],
        "x2_band_hi": [5e-3, 0.0, 0.0, 0.0, 1.0],
        "u_band_lo": [-0.1, -0.1, -0.1, -0.1, -5.0],
        "u_band_hi": [0.2, 0.2, 0.3, 0.4, 5.0],
    }


def test_row_stats_median_worst_failed_and_above():
    s = row_stats(_cols())
    assert s["n"] == 5 and s["failed"] == 1
    assert s["x1_band"] == pytest.approx((0.15e-3, 0.4e-3))  # median of 0.05, 0.1, 0.2, 0.4 mm
    assert s["x2_band"] == pytest.approx((3.5e-3, 5e-3))  # |.| max of each run: 5, 2, 3, 4 mm/s
    assert s["u_band"] == pytest.approx((0.25, 0.4))
    assert s["above"] == 2  # 0.4 mm > 0.3 mm, and the failed run


def test_markdown_marks_a_failed_row_and_keeps_the_columns():
    ok = {"name": "a", "sets": [], "n": 4, "failed": 0, "above": 0, "x1_band": (7.6e-5, 1.14e-4)}
    ok.update(x2_band=(1.55e-3, 1.63e-3), u_band=(0.213, 0.226))
    bad = dict(ok, name="b", failed=1, above=1)
    md = table_markdown([ok, bad]).splitlines()
    assert md[0] == "| sensors and estimator | x1 (mm) | x2 (mm/s) | u (V) | x1 > 0.3 mm | runs |"
    assert md[2] == "| a | 0.076 / 0.114 | 1.55 / 1.63 | 0.213 / 0.226 | 0 | 4 |"
    assert md[3] == "| b | 0.076 / diverged | 1.55 / diverged | 0.213 / diverged | 1 | 4 (1 failed) |"


def test_row_study_is_the_deployed_eha_over_the_seeds():
    st = row_study(Row("x", ("observer.output.L=3e3", "controller.feedback=output")), range(3))
    assert st["base"] == "eha" and st["controllers"] == ["dobtsmc"]
    assert st["set"]["sim.observer"] == "discrete" and st["set"]["metrics.window"] == [15.0, 30.0]
    assert st["set"]["observer.output.L"] == 3e3 and st["set"]["controller.feedback"] == "output"
    assert st["grid"] == {"noise.seed": [0, 1, 2]}
    plants = row_study(DEFAULT_ROWS[0], range(2), range(4))
    assert plants["set"]["plant.variation"] == "random" and plants["set"]["sim.observer"] == "continuous"
    assert plants["grid"] == {"plant.variation_seed": [0, 1, 2, 3], "noise.seed": [0, 1]}
    assert "sim.observer=discrete" in BASE_SETS


def test_rows_file_is_read_and_bad_ones_are_refused(tmp_path, capsys):
    good = tmp_path / "rows.toml"
    good.write_text('[[row]]\nname = "Kalman"\nset = ["observer.output.L=3e3"]\n')
    assert read_rows(str(good)) == (Row("Kalman", ("observer.output.L=3e3",)),)
    good.write_text('[[row]]\nname = "design"\nbase = "eha-position"\n')
    assert read_rows(str(good)) == (Row("design", (), "eha-position"),)
    assert row_study(read_rows(str(good))[0], range(1))["base"] == "eha-position"
    bad = tmp_path / "bad.toml"
    for text in (
        '[[row]]\nname = ""\n',
        '[[row]]\nname = "a"\nbase = 3\n',
        '[[row]]\nname = "a"\nset = ["no equals sign"]\n',
        "x = 1\n",
        "[[row",
    ):
        bad.write_text(text)
        with pytest.raises(ConfigError):
            read_rows(str(bad))
    assert main(["--rows", str(bad), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")


def test_deployed_full_state_row_matches_the_outside_measurement(tmp_path, capsys):
    # (measured outside the project, the same law): deployed full state, seeds 0-9, 15-30 s,
    # max |x1| median / worst 0.076 / 0.114 mm.  5 %: reproduced to three figures; the margin is for the
    # last bits of libm on another machine, which the sliding loop amplifies over 15 s
    rows = tmp_path / "rows.toml"
    rows.write_text('[[row]]\nname = "deployed full state"\nset = []\n')
    assert main(["--rows", str(rows), "--workers", "1", "--out", str(tmp_path / "t")]) == 0
    line = next(r for r in capsys.readouterr().out.splitlines() if r.startswith("| deployed full state |"))
    med, worst = (float(v) for v in line.split("|")[2].split("/"))
    assert med == pytest.approx(0.076, rel=0.05) and worst == pytest.approx(0.114, rel=0.05)
    assert line.endswith("| 0 | 10 |")  # no run above 0.3 mm, 10 runs
    assert (tmp_path / "t" / "table.md").is_file() and (tmp_path / "t" / "row0" / "results.parquet").is_file()


def test_docs_table_is_the_generators_for_the_default_rows():
    # docs/sensing.md "Sensor sets": the block between the markers has the generator's header and one line per
    # row of DEFAULT_ROWS, in order, and the doc names the command that regenerates it
    import os

    path = os.path.join(where.TESTS, "..", "docs", "sensing.md")
    text = open(path).read()
    assert "python benchmarks/sensor_table.py --workers 2" in text
    block = text.split("<!-- sensor-table: begin", 1)[1].split("<!-- sensor-table: end -->", 1)[0]
    lines = [ln for ln in block.splitlines()[1:] if ln.strip()]
    assert lines[:2] == table_markdown([]).splitlines()
    assert [ln.split(" | ")[0][2:] for ln in lines[2:]] == [r.name for r in DEFAULT_ROWS]
    assert all(ln.count("|") == lines[0].count("|") for ln in lines)


# the spread of the table's numbers when only the last bits of the runs change (docs/engine.md, "Reproducibility"):
# 0.074 over OpenBLAS's 8 kernels before the design was CPU-independent, 0.067 with glibc's libm without FMA, 0 with
# numpy 2.2.6 / scipy 1.13.1 / numba 0.68.0; the margin makes it 0.10
REL = 0.10


@pytest.mark.slow
def test_documented_table_is_what_the_script_prints(documented_scripts):
    # docs/sensing.md "Sensor sets": DEFAULT_ROWS over noise seeds 0-9 (90 runs of 30 s, about a minute on 2 workers),
    # the same numbers under the lock (tests/documented.py), within REL elsewhere.  The script is run as docs/sensing.md
    # writes it, once for this test and the page's run (tests/test_docs.py; the documented_scripts fixture)
    import os

    import documented  # tests/documented.py

    here = where.TESTS
    code, stdout, stderr, _ = documented_scripts.run("python benchmarks/sensor_table.py --workers 2")
    assert code == 0, stderr[-3000:]
    printed = "\n".join(ln for ln in stdout.splitlines() if ln.startswith("|"))
    text = open(os.path.join(here, "..", "docs", "sensing.md"), encoding="utf-8").read()
    block = text.split("<!-- sensor-table: begin", 1)[1].split("<!-- sensor-table: end -->", 1)[0]
    doc = "\n".join(ln for ln in block.splitlines() if ln.startswith("|"))
    diff = documented.differences(printed, doc, rel=REL)
    assert diff == [], "\n".join(diff)

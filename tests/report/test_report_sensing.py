"""report/sensing.py: the eha-sensing sweep's bands against Remark 3's lag, per sign source.

A hand-made results table (the columns `dobtsmc sweep` writes) with known values: the
medians and worst seeds are checked against values computed by hand here, not by the
module.
"""

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dobtsmc.report.sensing import main, plot_sensing, sensing_table, table_markdown


def _rows():
    rows, run = [], 0
    for src in ("exact", "remark3", "observer"):
        for m in (1, 4):
            for seed in (0, 1, 2):
                # x1 half-width in mm: exact 0.05 + 0.01 seed; remark3 1/m + 0.1 seed; observer 0.2 (+ a
                # different value at m = 4, which must be ignored: the module reads the smallest m)
                x1 = {"exact": 0.05 + 0.01 * seed, "remark3": 1.0 / m + 0.1 * seed, "observer": 0.2 if m == 1 else 9.0}[
                    src
                ] * 1e-3
                rows.append(
                    {
                        "run": run,
                        "controller": "dobtsmc",
                        "controller.sign": src,
                        "controller.sign_lag": m,
                        "noise.seed": seed,
                        "x1_band_lo": -x1,
                        "x1_band_hi": 0.5 * x1,
                        "x2_band_lo": -1e-3,
                        "x2_band_hi": 2e-3 * (1 + seed),
                        "u_band_lo": -0.1 * m,
                        "u_band_hi": 0.05,
                        "u_tv_per_s": 30.0 + seed,
                        "sign_agreement": 0.5,
                        "status": "ok",
                        "reason": "",
                    }
                )
                run += 1
    rows.append(dict(rows[0], run=run, status="failed", x1_band_lo=-1.0))  # a failed run is left out
    return rows


@pytest.fixture()
def results(tmp_path):
    rows = _rows()
    table = pa.table({k: [r[k] for r in rows] for k in rows[0]})
    path = tmp_path / "results.parquet"
    pq.write_table(table, path)
    return tmp_path


def test_table_medians_and_worst_seeds(results):
    t = sensing_table(str(results / "results.parquet"))
    assert list(t) == ["exact", "remark3", "observer"]
    assert list(t["exact"]) == [1] and list(t["observer"]) == [1] and list(t["remark3"]) == [1, 4]
    assert t["exact"][1]["x1_band"] == pytest.approx((0.06e-3, 0.07e-3))
    assert t["exact"][1]["n"] == 3  # the failed run is not counted
    assert t["remark3"][4]["x1_band"] == pytest.approx((0.35e-3, 0.45e-3))
    assert t["observer"][1]["x1_band"] == pytest.approx((0.2e-3, 0.2e-3))
    assert t["remark3"][4]["x2_band"] == pytest.approx((4e-3, 6e-3))
    assert t["remark3"][4]["u_band"] == pytest.approx((0.4, 0.4))
    assert t["remark3"][1]["u_tv_per_s"] == pytest.approx((31.0, 32.0))
    md = table_markdown(t)
    assert "| Remark 3, m = 4 | 0.35 / 0.45 |" in md and md.count("\n") == 5


def test_figure_and_command(results, capsys):
    t = sensing_table(str(results / "results.parquet"))
    path = plot_sensing(t, str(results / "f.png"))
    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert main([str(results)]) == 0
    assert (results / "bands_vs_lag.png").is_file() and "Remark 3, m = 1" in capsys.readouterr().out


def test_command_without_a_sweep_exits_2(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sweep" in err and "results.parquet" in err


def test_not_a_sensing_sweep_exits_2(tmp_path, capsys):
    pq.write_table(pa.table({"run": [0], "status": ["ok"]}), tmp_path / "results.parquet")
    assert main([str(tmp_path)]) == 2
    assert "controller.sign" in capsys.readouterr().err

"""A reference given as a table (``reference.table``): the documented rule (docs/tracking.md, "A reference from a
table") against closed forms, and the refusals, one line each naming the key."""

from __future__ import annotations

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario, simulate
from dobtsmc.sim.engine import reference_at


def _write(path, header, rows) -> str:
    with open(path, "w") as fh:
        fh.write(",".join(header) + "\n")
        for row in rows:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return str(path)


def _scenario(path, t_end=1.0):
    return load_scenario("numerical", [f"reference.table={path}", f"sim.t_end={t_end}", "sim.dt=1e-3"])


def test_missing_derivatives_are_second_order_differences_exact_on_a_quadratic(tmp_path):
    # r = 0.3 t^2 - 0.2 t + 0.1 on an uneven grid: second-order differences (inside and at both ends) are exact
    # for a quadratic, so r' = 0.6 t - 0.2 and r'' = 0.6 to rounding
    t = np.concatenate([np.linspace(-0.1, 0.5, 7), np.linspace(0.55, 1.2, 14)])
    path = _write(tmp_path / "q.csv", ["t", "r"], np.column_stack([t, 0.3 * t**2 - 0.2 * t + 0.1]))
    sc = _scenario(path)
    for tk in (0.0, 0.1, 0.55, 1.0):  # rows' times: the row's values
        np.testing.assert_allclose(
            reference_at(sc, tk), [0.3 * tk**2 - 0.2 * tk + 0.1, 0.6 * tk - 0.2, 0.6], rtol=0, atol=1e-12
        )


def test_given_columns_are_taken_and_samples_between_rows_interpolated_linearly(tmp_path):
    t = np.linspace(0.0, 2.0, 5)  # rows every 0.5 s
    path = _write(tmp_path / "g.csv", ["r_d1", "t", "r"], np.column_stack([np.cos(t), t, np.sin(t)]))  # any order
    sc = _scenario(path)
    got = reference_at(sc, 0.25)
    assert got[0] == pytest.approx((np.sin(0.0) + np.sin(0.5)) / 2, abs=1e-15)
    assert got[1] == pytest.approx((np.cos(0.0) + np.cos(0.5)) / 2, abs=1e-15)  # given: not differentiated
    res = simulate(sc, "dobtsmc", observer="discrete")
    assert np.array_equal(res["r"][::500], np.sin(t[:3]))  # a sample at a row's time: that row exactly


@pytest.mark.parametrize(
    "header,rows,t_end,message",
    [
        (["t", "r"], [[0, 0], [0.5, 1], [0.9, 2]], 1.0, r"covers t in \[0, 0.9\] s; the run needs \[0, 1\] s"),
        (
            ["t", "r"],
            [[0, 0], [0.5, 1], [0.5, 2], [1, 3]],
            1.0,
            r"t must be strictly increasing \(row 4: 0.5 after 0.5\)",
        ),
        (["t", "r", "r_d3"], [[0, 0, 0], [0.5, 1, 0], [1, 2, 0]], 1.0, "the plant's order n = 2 uses r..r_d2"),
        (["t", "x"], [[0, 0], [0.5, 1], [1, 2]], 1.0, "has a column 'x'"),
        (["t", "r"], [[0, 0], [1, 1]], 1.0, "at least 3"),
    ],
)
def test_a_bad_table_is_refused_in_one_line_naming_the_key(tmp_path, header, rows, t_end, message):
    path = _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(ConfigError, match=message) as exc:
        _scenario(path, t_end)
    assert str(exc.value).startswith("reference.table") and "\n" not in str(exc.value)


def test_a_table_is_relative_to_its_scenario_file(tmp_path):
    (tmp_path / "sub").mkdir()
    t = np.linspace(0.0, 1.0, 11)
    _write(tmp_path / "sub" / "r.csv", ["t", "r"], np.column_stack([t, 0.5 * t]))
    (tmp_path / "sub" / "s.toml").write_text('base = "numerical"\n[reference]\ntable = "r.csv"\n')
    sc = load_scenario(str(tmp_path / "sub" / "s.toml"), ["sim.t_end=1"])
    assert reference_at(sc, 0.5)[0] == 0.25


def test_the_naming_rule_of_the_exports_by_its_documented_examples():
    # docs/deploy.md, "Names and units": the rule applied by hand to each example
    from dobtsmc.export.names import signals

    names = '["omega dot", "i (A)"]'
    sc = load_scenario("numerical", [f"plant.state_names={names}", "plant.input_name=omega dot"])
    sig = signals(sc, "dobtsmc")
    assert [x.name for x in sig.y] + [sig.u.name] == ["omega_dot", "i__A_", "omega_dot_2"]
    sc = load_scenario("numerical", ['plant.state_names=["2nd", "int"]', "plant.input_name=r"])
    sig = signals(sc, "dobtsmc")
    assert [x.name for x in sig.y] + [sig.u.name] == ["s_2nd", "int_", "r_"]


@pytest.mark.parametrize("kind", ["device", "pipe"])
def test_a_table_that_is_not_a_regular_file_is_refused_not_read_for_ever(tmp_path, kind):
    import os
    import subprocess
    import sys

    path = "/dev/zero" if kind == "device" else str(tmp_path / "fifo")
    if kind == "pipe":
        os.mkfifo(path)
    code = f"from dobtsmc import load_scenario\nload_scenario('numerical', ['reference.table={path}'])"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30)
    last = proc.stderr.strip().splitlines()[-1]
    assert "ConfigError: reference.table" in last and "not a regular file" in last, proc.stderr[-500:]

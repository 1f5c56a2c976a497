"""The four kinds of report.html in headless Chromium: loaded from file:// with the network blocked, zero
requests, no console error, every figure drawn with the expected number of traces, a zoom on the time axis
changes the visible range.  Small runs only; benchmarks/bench_report_html.py measures the large ones.

Skipped (with the reason) where Playwright or Debian's ``chromium`` is missing; .ci/run installs both.
"""

from __future__ import annotations

import os
import sys

import pytest

import where  # tests/where.py: the tests folder and the repository

sys.path.insert(0, where.TESTS)
from browser_probe import browser_missing, probe  # noqa: E402


pytest.importorskip("bokeh", reason="the report extra (Bokeh) is not installed")
_why = browser_missing()
pytestmark = pytest.mark.skipif(_why is not None, reason=f"no headless browser: {_why}")

INK = 200  # sampled non-white pixels of a figure's canvas beyond its frame: something was drawn


def _clean(r):
    assert r["requests"] == [], r["requests"]
    assert r["errors"] == [], r["errors"]


def _drawn(r, expected):
    assert [f["renderers"] for f in r["figures"]] == expected
    assert all(f["filled"] == f["renderers"] for f in r["figures"]), r["figures"]
    assert all(f["ink"] > INK for f in r["figures"]), r["figures"]


def test_run_report_in_chromium(tmp_path):
    from dobtsmc.runner import simulate_to_folder

    out = tmp_path / "run"
    simulate_to_folder("numerical", sets=["sim.t_end=0.5", "metrics.window=[0, 0.5]"], out=str(out), plots=False)
    from dobtsmc import SimulationResult

    results = {c: SimulationResult.from_parquet(str(out / f"{c}.parquet")) for c in ("tsmc", "esosmc", "dobtsmc")}
    names = list(dict.fromkeys(n for r in results.values() for n in r.names))
    # the answer first: x1 and u, each linear and |.| on a log axis; then every other signal (folded)
    panels = ["x1", "x1", "u", "u"] + [n for n in names if n not in ("x1", "u")]
    expected = [sum(n in r for r in results.values()) for n in panels]  # one trace per controller with the signal
    hidden = """() => { const out = {};
        for (const m of Bokeh.documents[0].all_models) if (m.type === "GlyphRenderer" && !m.visible)
            out[m.data_source.name.split("/")[0]] = (out[m.data_source.name.split("/")[0]] || 0) + 1;
        return out; }"""

    def switch_off_tsmc(page):
        page.uncheck("input[onchange*='\"tsmc\"']")
        return page.evaluate(hidden)

    r = probe(str(out / "report.html"), zoom=True, then=switch_off_tsmc)
    _clean(r)
    _drawn(r, expected)
    assert r["then"] == {"tsmc": len(results["tsmc"].names) + 2}  # every TSMC trace, in every plot, and only those
    (a0, b0), (a1, b1) = r["zoom"]["before"], r["zoom"]["after"]
    assert (a0, b0) == pytest.approx((0.0, 0.5))
    assert a0 < a1 < b1 < b0 and (b1 - a1) < 0.5 * (b0 - a0)  # the dragged span is now the visible range


def test_the_browser_writes_nothing_outside_its_temporary_folders(tmp_path):
    from dobtsmc.plotting.html.tune import write_tune_report

    watched = [os.path.expanduser(p) for p in ("~/.config/chromium", "~/.cache/dconf", "~/.pki")]

    def state():
        out = {}
        for top in watched:
            for root, _dirs, files in os.walk(top):
                for f in files:
                    full = os.path.join(root, f)
                    out[full] = os.stat(full).st_mtime_ns
        return out

    before = state()
    path = tmp_path / "report.html"
    rows = [{"number": 0, "state": "COMPLETE", "value": 1.0, "feasible": True}]
    score = {"value": 1.0, "objective": 1.0, "feasible": True, "terms": {}, "constraints": {}}
    write_tune_report("demo", rows, ("-", {}), (score, score), [], str(path))
    _clean(probe(str(path)))
    assert state() == before  # no file added or changed under the user's chromium, dconf or NSS folders


def _small_study(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(
        'name = "small"\nbase = "numerical"\nseed = 3\nsamples = 2\ncontrollers = ["esosmc", "dobtsmc"]\n'
        'save_series = true\n[set]\n"sim.t_end" = 0.5\n"metrics.window" = [0.0, 0.5]\n'
        '[grid]\n"observer.dob.L" = [1.0, 3.0]\n'
    )
    return path


def test_study_report_in_chromium(tmp_path):
    from dobtsmc.analysis.study import run_study

    res = run_study(str(_small_study(tmp_path)), str(tmp_path / "sw"), workers=1, progress=False)
    fields = """() => { const f = Bokeh.documents[0].get_model_by_name("dobtsmc-scatter");
        return [f.renderers[0].glyph.y.field, f.left[0].axis_label]; }"""
    dist = """() => { const d = Bokeh.documents.find((x) => x.get_model_by_name("dobtsmc-distribution"));
        return [d.get_model_by_name("dobtsmc-distribution").title.text, d.get_model_by_name("dobtsmc-dots").data.y]; }"""

    def choose(page):  # pick another metric for the scatter's y axis, and another distribution
        before = page.evaluate(fields)
        page.select_option("#dobtsmc-sy", index=2)
        d0 = page.evaluate(dist)
        page.select_option("#dobtsmc-dm", index=1)
        chosen_d = page.eval_on_selector("#dobtsmc-dm", "(e) => e.value")
        return (
            before,
            page.evaluate(fields),
            page.eval_on_selector("#dobtsmc-sy", "(e) => e.value"),
            d0,
            page.evaluate(dist),
            chosen_d,
        )

    r = probe(os.path.join(res.out, "report.html"), then=choose)
    _clean(r)
    before, after, chosen, d0, d1, chosen_d = r["then"]
    assert after[0] == chosen != before[0] and after[1].startswith(chosen)  # the plot and its label follow
    cols = res.table.to_pydict()
    import math

    metrics = [m for m in res.study.metric_columns if any(v is not None and math.isfinite(v) for v in cols[m])]
    n_groups = len(res.study.controllers)
    # the distributions: whiskers, boxes, medians, dots (4 renderers, every group); the scatter: one per controller
    _drawn(r, [4, n_groups])
    assert d0[0] == metrics[0] and d1[0] == chosen_d == metrics[1]  # the menu loads the metric's boxes and dots
    ok = [s == "ok" for s in cols["status"]]
    finite = sorted(v for v, o in zip(cols[metrics[1]], ok) if o and v is not None and math.isfinite(v))
    assert sorted(d1[1]) == pytest.approx(finite)  # every ok run's value, as a dot
    text = open(os.path.join(res.out, "report.html"), encoding="utf-8").read()
    assert "href='series/run0000000-esosmc.csv'" in text  # a link per run to its saved series


def test_tune_report_in_chromium(tmp_path):
    from dobtsmc.plotting.html.tune import write_tune_report

    rows = [
        {"number": i, "state": "COMPLETE", "value": v, "feasible": v < 10, "L": 1.0 + i}
        for i, v in enumerate([3.0, 100.0, 2.0, 2.5, 1.5, 1.7])
    ]
    best = {
        "value": 1.5,
        "objective": 1.5,
        "feasible": True,
        "terms": {"q0.95(x1)": 1.5},
        "constraints": {"max(x1) le 2": 1.6},
    }
    base = {
        "value": 3.0,
        "objective": 3.0,
        "feasible": True,
        "terms": {"q0.95(x1)": 3.0},
        "constraints": {"max(x1) le 2": 1.9},
    }
    path = tmp_path / "report.html"
    write_tune_report("demo", rows, ("|Spearman rho|", {"L": 0.8}), (best, base), [["L", "3.0", 5.0]], str(path))
    r = probe(str(path))
    _clean(r)
    _drawn(r, [3, 1])  # history (feasible, infeasible, best so far), importance
    assert "0.4" in path.read_text(encoding="utf-8")  # the constraint's margin: 2 - 1.6


def test_claims_report_filters_by_verdict_in_chromium(tmp_path):
    from dobtsmc.plotting.html.claims import write_claims_report

    claims = [
        {"id": "a", "paper": "3.4 s", "obtained": "3.45 s", "verdict": "reproduced", "note": "x; tolerance +-0.1 s"},
        {"id": "b", "paper": "0.08", "obtained": "0.2", "verdict": "not reproduced", "note": "y " * 200},
    ]
    sections = {"numerical": {"figures": ["fig1_x1.png"], "choices": ["c1"]}}
    path = tmp_path / "report.html"
    write_claims_report(claims, sections, {"a": "Sec. 4.1, Fig. 1"}, str(path))
    visible = "() => [...document.querySelectorAll('#claims tbody tr')].filter((t) => t.offsetParent).length"

    def filter_(page):
        shown = [page.evaluate(visible)]
        page.uncheck("input.verdict[value='reproduced']")
        return shown + [page.evaluate(visible)]

    r = probe(str(path), then=filter_)
    _clean(r)
    _drawn(r, [1])
    assert r["then"] == [2, 1]  # both rows, then only the one not reproduced
    text = path.read_text(encoding="utf-8")
    assert "href='numerical/fig1_x1.png'" in text and "tolerance +-0.1 s" in text

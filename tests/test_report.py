"""The reproduction report: claim ids, verdicts and files."""
import json
import os
import tomllib

import pytest

from dobtsmc.report.reproduce import VERDICTS, paper_claims, reproduce

SHARED = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "paper", "claims.toml")


def test_packaged_claims_match_the_shared_paper_claims():
    # the package ships a copy (a fresh machine has no shared/): distinct ids of both sections, each with
    # the paper's text; beside the shared paper folder it must be the same list
    packaged = paper_claims()["claim"]
    ids = [c["id"] for c in packaged]
    assert len(ids) == len(set(ids)) and {i.split(".")[0] for i in ids} == {"num", "eha"}
    assert all(isinstance(c.get("text"), str) and c["text"] for c in packaged)
    if os.path.isfile(SHARED):
        with open(SHARED, "rb") as fh:
            shared = tomllib.load(fh)
        assert ids == [c["id"] for c in shared["claim"]]


@pytest.mark.slow
def test_reproduce_numerical_quick(tmp_path):
    out = tmp_path / "rep"
    claims = reproduce("numerical", str(out), quick=True)
    ids = [c["id"] for c in paper_claims()["claim"] if c["id"].startswith("num.")]
    assert [c["id"] for c in claims] == ids
    assert all(c["verdict"] in VERDICTS for c in claims)
    on_disk = json.loads((out / "claims.json").read_text())
    assert on_disk == json.loads(json.dumps(claims, default=str))
    assert {c["id"]: c["verdict"] for c in claims}["num.L_tradeoff"] == "not comparable"  # skipped by --quick
    assert sum(c["verdict"] == "reproduced" for c in claims) == len(ids) - 1
    report = (out / "report.md").read_text()
    assert "| num.est_err.dob |" in report and "sim.observer = discrete" in report
    for f in ("fig1_x1.png", "fig2_d1_x2.png", "fig3_control.png", "fig4_estimation_error.png", "fig5_sigma.png",
              "scenario_numerical.toml"):
        assert (out / "numerical" / f).is_file(), f

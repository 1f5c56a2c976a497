"""The reproduction report: claim ids, verdicts and files."""

import where  # tests/where.py: the tests folder and the repository
import json
import os
import tomllib

import pytest

from dobtsmc.report.claims import VERDICTS, paper_claims
from dobtsmc.report.reproduce import reproduce

SHARED = os.path.join(where.TESTS, "..", "..", "shared", "paper", "claims.toml")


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
    for f in (
        "fig1_x1.png",
        "fig2_d1_x2.png",
        "fig3_control.png",
        "fig4_estimation_error.png",
        "fig5_sigma.png",
        "scenario_numerical.toml",
    ):
        assert (out / "numerical" / f).is_file(), f


def test_claims_module_is_a_leaf_of_the_report():
    # report/claims.py imports nothing of the package: the sections import it and reproduce imports the sections
    import ast
    import subprocess
    import sys

    import dobtsmc.report.claims as claims_mod

    tree = ast.parse(open(claims_mod.__file__).read())
    imported = ["." * n.level + (n.module or "") for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if m.startswith(("dobtsmc", "."))], imported
    code = "import sys, dobtsmc.report.claims; print(sorted(m for m in sys.modules if m.startswith('dobtsmc.report.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['dobtsmc.report.claims']"


def test_claim_refuses_an_unknown_verdict():
    from dobtsmc.report.claims import Claim, verdict

    assert [verdict(True), verdict(False), verdict(True, comparable=False)] == list(VERDICTS)
    with pytest.raises(ValueError, match="verdict 'maybe'"):
        Claim("num.settle.esosmc", "about 3.4 s", "3.4 s", "maybe", "")


def test_report_cites_the_packaged_claims_and_writes_the_tolerance_rules_out():
    # report.md named `claims.toml`, which is not in the package, and the EHA notes
    # pointed at "(module docstring)" for the tolerance
    from dobtsmc.report import eha_claims
    from dobtsmc.report.reproduce import render_report

    text = render_report({}, [])
    assert "`dobtsmc/report/paper_claims.toml`" in text and "`claims.toml`" not in text
    rules = text.split("## Tolerance rules", 1)[1]
    assert f"factor {eha_claims.TOL_FACTOR:g}" in rules and "+-0.1 s" in rules and "+-25 %" in rules
    note = eha_claims._tol_note(1.5)
    assert "module docstring" not in note and "[1/2, 2]" in note


def test_report_states_which_observer_mode_each_section_uses():
    # the EHA's deployable values and verdicts come from the deployed (discrete) mode, the
    # continuous (the paper's Simulink block) value beside them; Section 4.1 reproduces the paper's own figures
    # in its Simulink setting (continuous) and says so
    from dobtsmc.report.reproduce import render_report

    rules = render_report({}, []).split("## Tolerance rules", 1)[1]
    sec42 = next(line for line in rules.splitlines() if line.startswith("- Which observer mode, Section 4.2"))
    assert "`--set sim.observer=discrete`" in sec42 and "`--set sim.observer=continuous`" in sec42
    assert "every EHA verdict" in sec42 and "Simulink" in sec42
    sec41 = next(line for line in rules.splitlines() if line.startswith("- Which observer mode, Section 4.1"))
    assert 'sim.observer = "continuous"' in sec41 and "Simulink" in sec41

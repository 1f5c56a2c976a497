"""Output feedback is structure: a state-feedback kernel (and its C) carries none of the output-chain observer."""

import ast
import re

import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.controllers.kernel import kernel_source
from dobtsmc.controllers.layout import N_OBS2, Layout
from dobtsmc.export.cexport import translate
from dobtsmc.export.cgen import fold_flags


@pytest.mark.parametrize("n, channels", [(2, (0,)), (3, (0, 1))])
def test_state_feedback_layout_has_no_output_observer(n, channels):
    # continuous states: n + 1 per observed channel (eq. 34), eq. (32)'s z4..z6, Remark 3's integral (eq. 31);
    # output feedback adds the output chain's y..y^(n-1), D, D' (n + 2) with n + 2 lambdas, mus and rates
    st, out = Layout(n, n, channels), Layout(n, n, channels, output=True)
    ks, ko = st.constants(), out.constants()
    assert ks["S_NC"] == len(channels) * (n + 1) + N_OBS2 + 1
    assert ko["S_NC"] - ks["S_NC"] == n + 2
    assert ko["P_SIZE"] - ks["P_SIZE"] == 2 * (n + 2)
    assert ko["W_SIZE"] - ks["W_SIZE"] == n + 2
    assert (ks["N_OUT"], ks["OUTPUT_FB"], ko["N_OUT"], ko["OUTPUT_FB"]) == (0, False, n + 2, True)


def test_one_run_builds_one_structure_per_controller_feedback():
    # the EHA keeps ESOSMC on state feedback when controller.feedback = "output" ([controller.esosmc])
    sc = load_scenario("eha", ["controller.feedback=output", "sim.t_end=0.05"])
    dob, eso = sc.spec("dobtsmc"), sc.spec("esosmc")
    assert dob.layout.output and not eso.layout.output
    assert "OUTPUT_FB = True\n" in kernel_source(dob.layout, sc.plant)
    assert "OUTPUT_FB = False\n" in kernel_source(eso.layout, sc.plant)
    assert "Dhat" in simulate(sc, "dobtsmc").names and "Dhat" not in simulate(sc, "esosmc").names


def _function_bodies(c_text: str) -> str:
    return "\n".join(line for line in c_text.splitlines() if not line.startswith("#define"))


@pytest.mark.parametrize("controller", ["tsmc", "esosmc", "dobtsmc"])
def test_state_feedback_c_export_has_no_output_observer_code(controller):
    _, c = translate(load_scenario("numerical"), controller)
    code = _function_bodies(c)
    for name in ("output_deriv", "OUTPUT_FB", "S_OUT", "W_DZ", "P_OUT_K", "P_OUT_MU", "N_OUT"):
        assert name not in code, name
    # a declaration (any type, not a statement such as return x[0];), not x[0] = ...
    assert not re.search(r"\b(?!return\b|else\b)\w+\s+\w+\s*\[\s*0\s*\]\s*[;=]", c), "a zero-length array"
    _, co = translate(load_scenario("numerical", ["controller.feedback=output"]), controller)
    assert "output_deriv" in co and "OUTPUT_FB" not in _function_bodies(co)  # decided at export, not at run time
    assert len(co) > len(c)


def test_fold_flags_keeps_the_branch_a_flag_takes():
    src = """
def f(p, a):
    if F:
        a[0] = 1.0
    if p[0] == 1.0 and not F:
        a[1] = 2.0
    elif F:
        a[2] = 3.0
    else:
        a[3] = 4.0
    x = 1.0 if F or p[1] > 0.0 else 2.0
    if g(p) and not F:
        a[4] = 5.0
    return x
"""
    off = """
def f(p, a):
    if p[0] == 1.0:
        a[1] = 2.0
    else:
        a[3] = 4.0
    x = 1.0 if p[1] > 0.0 else 2.0
    if g(p):
        a[4] = 5.0
    return x
"""
    on = """
def f(p, a):
    a[0] = 1.0
    a[2] = 3.0
    x = 1.0
    if g(p) and not F:
        a[4] = 5.0
    return x
"""  # g(p) is a call: `g(p) and False` is not folded away (the call's effects stay)
    node = ast.parse(src).body[0]
    for flag, want in ((False, off), (True, on)):
        assert ast.unparse(fold_flags(node, {"F": flag})) == ast.unparse(ast.parse(want).body[0])
    assert ast.unparse(node) == ast.unparse(ast.parse(src).body[0])  # the source is not touched


# With tracking the kernel reads the reference r..r^(n) from w[W_REF:]; a regulation export folds those reads
# away (dobtsmc.export.cgen.fold_reference: `a - 0.0` is `a`, the PREFILTER branches are dropped), so its C is the
# C of before tracking except for what tracking adds by design, which _by_design takes out of the new text: the
# layout's new constants (PREFILTER, the empty blocks P_PRE_AD, P_PRE_BD, S_PRE, W_CMD; W_REF and the scratch's
# W_SIZE grown by the n + 1 entries of r..r^(n), unused here) and the kernel's init taking w (the reference at
# t0: unused, `(void)w`), with the zeroed w P_init passes it; and the Kalman estimator's constants (KALMAN, N_KF, ...,
# the empty blocks P_KF_M, S_KF, W_KFX, ...).  Everything else must be the baseline's text.
def _c_code(text: str) -> str:
    """The C text without its comments."""
    return re.sub(r"/\*.*?\*/|//[^\n]*", "", text, flags=re.S)


def _by_design(code: str, n: int) -> str:
    """A regulation export's C (comments stripped) without what tracking adds to it by design (above)."""
    code = re.sub(r"#define (\w+)_(PREFILTER|P_PRE_AD|P_PRE_BD|S_PRE|W_CMD) \d+\n", "", code)
    # the Kalman estimator's constants, its blocks empty without a sensor set
    code = re.sub(r"#define (\w+)_(KALMAN|N_KF|N_KM|N_KC|P_KF_M|P_KF_DOB|S_KF|S_KFU|S_KFN|W_KF[XKTI]) \d+\n", "", code)
    # ... and output's s no longer const (the estimator's update writes it; a signature is the unfolded source's)
    code = re.sub(
        r"(_k_core_output\(const (double|float) \*pc?, const (?:double|float) \*pn, )((?:double|float) \*s,)",
        r"\1const \3",
        code,
    )
    ref = re.search(r"#define (\w+)_W_REF (\d+)\n#define \w+_W_SIZE (\d+)\n", code)
    if ref is None or int(ref.group(3)) != int(ref.group(2)) + n + 1:
        raise AssertionError("W_REF, then W_SIZE = W_REF + n + 1 (the reference block last in the scratch)")
    code = code.replace(ref.group(0), f"#define {ref.group(1)}_W_SIZE {ref.group(2)}\n")
    init = re.search(r"static void \w+_k_core_init\([^)]*\)\n\{\n(?:    [^\n]*;\n)*?    \(void\)w;\n", code)
    if init is None:
        raise AssertionError("the kernel's init with its w unused")
    code = code.replace(
        init.group(0), re.sub(r", const (?:double|float) \*w\)", ")", init.group(0))[: -len("    (void)w;\n")]
    )
    code = re.sub(r"\n    \w+_real_t w\[\w+_W_SIZE\] = \{0\}; *\n(    \w+_k_core_init\([^;]*), w\);", r"\n\1);", code)
    return code


@pytest.mark.parametrize("name,ctrl", [("numerical", "dobtsmc"), ("eha", "esosmc")])
def test_a_regulation_exports_reference_plumbing_is_only_what_is_by_design(name, ctrl):
    """Without the baseline tree: what _by_design takes out is there, and after it nothing of the reference is."""
    sc = load_scenario(name, ["sim.t_end=0.01"])
    _, c = translate(sc, ctrl)
    code = _by_design(_c_code(c), sc.plant.n)
    assert "W_REF" not in code and "W_CMD" not in code and "PREFILTER" not in code and "(void)w;" not in code
    _, c = translate(load_scenario(name + "-tracking", ["sim.t_end=0.01"]), ctrl)  # with a reference: all there
    assert c.count("W_REF") > 8 and "(void)w;" not in c

"""The exported controller's design constants as parameters: ``P_params_t``, ``P_init_params``, ``P_set_params``.

A design constant is **tunable** in the export when a change between two steps is safe and every constant of
the kernel's vector ``p`` derived from it has a closed form the C computes with the same libm calls as the
scenario (:mod:`dobtsmc.controllers.tuning`, translated): ``controller.c``, ``controller.alpha`` (not ESOSMC's:
its surface is linear), ``controller.T`` (with ``exp(-T Ts)`` and ``(1 - exp(-T Ts)) / T``),
``controller.gain``, the ``L`` of each observer in use (``observer.dob.L``, ``observer.dob2.L``,
``observer.output.L``: the gains ``lambda_j L^(1/(N-j+1))``) and the ESO's ``a1``, ``a2``, ``b``.  Each is a
field of ``P_params_t`` named after its key.  The others are **fixed** (baked in at export): the prefilter's
bandwidth (its ``Ad``, ``Bd`` come from a matrix exponential) and the Kalman design's bandwidth (its gain from
a Riccati solution); the FMU shows them read-only.

A tuned value the scenario's validation would refuse is refused: a code ``k >= 1`` (``P_BAD_<FIELD>``, the
first refused field in the order of the scenario's checks) is returned and the state is left as it was;
``P_params_error(k)`` gives the key and the rule.  ``controller.c`` must be positive and Hurwitz: the C tests
the Routh array's first column (the scenario the roots of the polynomial, :func:`~dobtsmc.controllers.params.hurwitz_ok`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..controllers.params import MODE_DOB, MODE_ESO, N_OBS2

__all__ = ["TUNING", "Constant", "c_text", "constants", "header_text", "helpers"]

TUNING = "dobtsmc/controllers/tuning.py"  # the closed forms, translated to C


@dataclass(frozen=True)
class Constant:
    """One design constant of the export: its scenario ``key``, the C ``field`` of ``P_params_t``, its values
    (``size`` of them), its ``unit`` (``""``: none declared), what it is (``doc``), the rule a tuned value must
    meet, and ``reason`` (empty: tunable; else why it is fixed)."""

    key: str
    field: str
    values: tuple
    unit: str
    doc: str
    rule: str = ""
    reason: str = ""
    vector: bool = False  # a list key (controller.c, controller.alpha): one scalar per element

    @property
    def size(self) -> int:
        return len(self.values)

    @property
    def tunable(self) -> bool:
        return not self.reason

    def names(self) -> list:
        """The FMU's variable names: ``key`` for a scalar, ``key[0]``, ``key[1]``, ... (0-based) for a list."""
        return [f"{self.key}[{i}]" for i in range(self.size)] if self.vector else [self.key]

    def fields(self) -> list:
        """The C l-values of the scalars, in the order of :meth:`names`."""
        return [f"{self.field}[{i}]" for i in range(self.size)] if self.vector else [self.field]


_POSITIVE = "must be > 0 and finite"


def _observer(spec, prefix: str, key: str, order: int, what: str) -> Constant:
    return Constant(
        f"{key}.L",
        f"{key.split('.', 1)[1]}_L",
        (float(getattr(spec, f"{prefix}_L")),),
        "",
        f"{what}: Lipschitz constant L (gains lambda_j L^(1/(N-j+1)), eq. 35, N = {order})",
        _POSITIVE + ", with finite gains lambda_j L^(1/(N-j+1))",
    )


def constants(scenario, controller: str) -> tuple:
    """``(tunable, fixed)``: the :class:`Constant` s of ``controller``'s export, in the order of the scenario's checks."""
    spec = scenario.spec(controller)
    plant, n = scenario.plant, spec.n
    out = [
        Constant(
            "controller.c",
            "c",
            tuple(float(x) for x in spec.c),
            "",
            "c_1..c_n of the surface (eqs. 3, 19, 36)",
            "each must be > 0 and finite, with p^n + c_n p^(n-1) + ... + c_2 p + c_1 Hurwitz",
            vector=True,
        )
    ]
    if spec.mode != MODE_ESO:
        out.append(
            Constant(
                "controller.alpha",
                "alpha",
                tuple(float(x) for x in spec.alpha),
                "1",
                "alpha_1..alpha_n (eqs. 8, 37)",
                "each must lie in (0, 1)",
                vector=True,
            )
        )
    out.append(
        Constant("controller.T", "T", (float(spec.T),), "s-1", "switching-filter constant (eqs. 6, 22)", _POSITIVE)
    )
    out.append(
        Constant(
            "controller.gain",
            "gain",
            (float(spec.gain),),
            plant.canonical_unit(n - 1, 2),
            "switching gain rho2 + kT + eta (eqs. 7, 23)",
            _POSITIVE,
        )
    )
    if spec.mode == MODE_DOB and not spec.output_feedback:
        out.append(_observer(spec, "dob", "observer.dob", n + 1, "channel DOB (eqs. 15, 34-35)"))
    if spec.uses_matched_observer:
        out.append(_observer(spec, "dob2", "observer.dob2", N_OBS2, "eq. (32)'s matched observer"))
    if spec.output_feedback:
        out.append(_observer(spec, "out", "observer.output", n + 2, "output-chain observer"))
    if spec.mode == MODE_ESO:
        for name, doc in (("a1", "a1"), ("a2", "a2"), ("b", "b")):
            out.append(Constant(f"observer.eso.{name}", f"eso_{name}", (float(getattr(spec, f"eso_{name}")),), "",
                                f"{doc} of the ESO (eq. 39)", _POSITIVE))  # fmt: skip
    return tuple(out), _fixed(spec)


def _fixed(spec) -> tuple:
    """The design constants baked in at export (no closed form the C could compute): read-only in the FMU."""
    fixed = []
    if spec.prefilter:
        fixed.append(
            Constant(
                "reference.bandwidth",
                "",
                (float(spec.ref_bandwidth),),
                "rad/s",
                "the command prefilter's bandwidth w",
                reason="fixed: its Ad, Bd come from a matrix exponential (expm) at export; re-export to change it",
            )
        )
    if spec.kalman:
        fixed.append(
            Constant(
                "observer.kalman.bandwidth",
                "",
                (float(spec.kalman_bw),),
                "rad/s",
                "the Kalman design's disturbance bandwidth (0: auto)",
                reason="fixed: the Kalman gain comes from a Riccati solution at export; re-export to change it",
            )
        )
    return tuple(fixed)


def helpers(tunable: tuple) -> tuple:
    """The functions of :data:`TUNING` the C needs (translated, as the kernel is)."""
    names = ["filter_pole", "filter_gain"]
    if any(c.field.endswith("_L") for c in tunable):
        names.append("observer_gain")
    return tuple(names)


def header_text(P: str, tr, tunable: tuple, ref: bool) -> str:
    """The header's part: ``P_params_t``, ``P_DEFAULT_PARAMS``, ``P_init_params``, ``P_set_params``,
    ``P_params_error`` and the codes ``P_BAD_*``."""
    fields = "\n".join(
        f"    {P}_real_t {c.field}{f'[{c.size}]' if c.vector else ''};  /* {c.key}: {c.doc} */" for c in tunable
    )
    codes = "\n".join(
        f"#define {P}_BAD_{c.field.upper()} {k}  /* {c.key} {c.rule} */" for k, c in enumerate(tunable, 1)
    )
    ref0 = f" const {P}_real_t ref0[{P}_NREF]," if ref else ""
    return f"""
/* The tunable design constants, each a field named after its scenario key (docs/deploy.md, "Tunable gains").
 * P_init_params(s, y0, &q) starts like P_init with them (the same bits as the scenario with these values);
 * P_set_params(s, &q) changes them from the next P_step on.  Either returns 0, or the code P_BAD_* of the
 * first value the scenario's validation would refuse, and then leaves s as it was.  Fixed at export: the
 * rest (listed in {P}.c). */
#define {P}_HAS_PARAMS 1
typedef struct {{
{fields}
}} {P}_params_t;
{codes}

extern const {P}_params_t {P}_DEFAULT_PARAMS;  /* the exported scenario's values: what {P}_init uses */
int {P}_init_params({P}_state_t *s, const {P}_real_t y0[{P}_NY],{ref0} const {P}_params_t *params);
int {P}_set_params({P}_state_t *s, const {P}_params_t *params);  /* between steps: from the next {P}_step on */
const char *{P}_params_error(int code);  /* the key and rule of a code ("" for 0) */
"""


def _initializer(c: Constant, tr) -> str:
    if c.vector:
        return f".{c.field} = {{{', '.join(tr.float_literal(v) for v in c.values)}}}"
    return f".{c.field} = {tr.float_literal(c.values[0])}"


def _check(P: str, c: Constant, k: int, spec, tr, names: dict) -> str:
    """The C lines checking one constant and writing its slots of ``p`` (the temporary of ``P_k_tune``)."""
    ok = "({v} > {zero} && isfinite({v}))"
    zero = tr.float_literal(0.0)
    one = tr.float_literal(1.0)
    if c.vector:
        slot = "C" if c.field == "c" else "ALPHA"
        cond = ok if c.field == "c" else "({v} > {zero} && {v} < " + one + ")"
        lines = [
            f"    for (i = 0; i < {c.size}; ++i) {{",
            f"        if (!{cond.format(v=f'q->{c.field}[i]', zero=zero)}) return {k};",
            f"        p[{P}_P_{slot} + i] = q->{c.field}[i];",
            "    }",
        ]
        if c.field == "c":
            lines.append(f"    if (!{P}_k_hurwitz(q->c)) return {k};")
        return "\n".join(lines)
    v = f"q->{c.field}"
    head = f"    if (!{ok.format(v=v, zero=zero)}) return {k};"
    if c.field == "T":
        return "\n".join(
            [
                head,
                f"    p[{P}_P_T] = {v};",
                f"    p[{P}_P_FA] = {names['filter_pole']}({v}, p[{P}_P_TS]);  /* exp(-T Ts) */",
                f"    p[{P}_P_FB] = {names['filter_gain']}({v}, p[{P}_P_TS]);  /* (1 - exp(-T Ts)) / T */",
            ]
        )
    if c.field == "gain":
        return f"{head}\n    p[{P}_P_GAIN] = {v};"
    if c.field.startswith("eso_"):
        return f"{head}\n    p[{P}_P_ESO_{c.field[4:].upper()}] = {v};"
    prefix, slot, order = {"dob_L": ("dob", "DOB_K", spec.n + 1), "dob2_L": ("dob2", "DOB2_K", N_OBS2),
                           "output_L": ("out", "OUT_K", spec.n + 2)}[c.field]  # fmt: skip
    lam = getattr(spec, f"{prefix}_lambda")
    table = ", ".join(tr.float_literal(float(x)) for x in lam)
    return "\n".join(
        [
            head,
            "    {",
            f"        static const {P}_real_t lambda[{order}] = {{{table}}};  /* {c.key[:-2]}.lambda (fixed) */",
            f"        for (i = 0; i < {order}; ++i) {{",
            f"            const {P}_real_t g = {names['observer_gain']}(lambda[i], {v}, {order}, i + 1);",
            f"            if (!isfinite(g)) return {k};",
            f"            p[{P}_P_{slot} + i] = g;",
            "        }",
            "    }",
        ]
    )


def _hurwitz(P: str, n: int, tr) -> str:
    """A static function: ``p^n + c_n p^(n-1) + ... + c_1`` Hurwitz by the Routh array (first column > 0)."""
    w = n // 2 + 2
    zero, one = tr.float_literal(0.0), tr.float_literal(1.0)
    return f"""
/* p^{n} + c_{n} p^{n - 1} + ... + c_1 Hurwitz (every root in Re < 0): the first column of the Routh array > 0 */
static int {P}_k_hurwitz(const {P}_real_t c[{n}])
{{
    {P}_real_t prev[{w}], cur[{w}], next[{w}];
    int i, j;
    for (j = 0; j < {w}; ++j) {{
        prev[j] = {zero};
        cur[j] = {zero};
        next[j] = {zero};
    }}
    prev[0] = {one};  /* the rows of the coefficients of p^{n}, p^{n - 2}, ... and of p^{n - 1}, p^{n - 3}, ... */
    for (j = 1; 2 * j <= {n}; ++j) prev[j] = c[{n} - 2 * j];
    for (j = 0; 2 * j + 1 <= {n}; ++j) cur[j] = c[{n} - 2 * j - 1];
    for (i = 1; i <= {n}; ++i) {{
        if (!(cur[0] > {zero})) return 0;
        for (j = 0; j + 1 < {w}; ++j) next[j] = (cur[0] * prev[j + 1] - prev[0] * cur[j + 1]) / cur[0];
        next[{w} - 1] = {zero};
        for (j = 0; j < {w}; ++j) {{
            prev[j] = cur[j];
            cur[j] = next[j];
        }}
    }}
    return 1;
}}
"""


def c_text(P: str, tr, spec, tunable: tuple, fixed: tuple, names: dict) -> str:
    """The source's part: ``P_DEFAULT_PARAMS``, the Routh test, ``P_k_tune`` (the vector ``p`` of a
    ``P_params_t``: the exported one with the tuned slots and their closed forms) and ``P_params_error``."""
    inits = ",\n    ".join(_initializer(c, tr) for c in tunable)
    checks = "\n".join(f"    /* {c.key} */\n{_check(P, c, k, spec, tr, names)}" for k, c in enumerate(tunable, 1))
    errors = "\n".join(f'    case {k}: return "{c.key} {c.rule}";' for k, c in enumerate(tunable, 1))
    fixed_lines = "".join(f"\n *   {c.key} = {c.values[0]!r} ({c.reason})" for c in fixed)
    return f"""
/* The tunable design constants (P.h).  Fixed at export, besides every other key listed above:{fixed_lines or " none."}
 */
const {P}_params_t {P}_DEFAULT_PARAMS = {{
    {inits}
}};
{_hurwitz(P, spec.n, tr)}
/* p of the tuned constants q: the exported vector with their slots and the slots derived from them, or the
 * code of the first value the scenario's validation would refuse (p is then partly written: not to be used). */
static int {P}_k_tune(const {P}_params_t *q, {P}_real_t p[{P}_P_SIZE])
{{
    int i;
    for (i = 0; i < {P}_P_SIZE; ++i) p[i] = {P}_params[i];
{checks}
    return 0;
}}

const char *{P}_params_error(int code)
{{
    switch (code) {{
    case 0: return "";
{errors}
    default: return "not a code of {P}_init_params / {P}_set_params";
    }}
}}
"""

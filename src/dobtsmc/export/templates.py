"""The C glue around the translated kernel: the header, the API wrapper, the replay test, the Makefile.

None of this is control math (that is translated from the kernel's Python); it is the
interface ``P_init`` / ``P_step`` (and, with a steps reference, ``P_set_command``) over a
caller-owned ``P_state_t``; an expression reference's C comes from :mod:`dobtsmc.expr.c`.
"""

from __future__ import annotations

import numpy as np

from ..controllers.params import PARAMS
from .tunables import c_text as tunables_c
from .tunables import header_text as tunables_header

__all__ = ["header", "c_source", "test_source", "makefile"]


def _array(values, tr) -> str:
    return ", ".join(tr.float_literal(float(v)) for v in values)


def header(*, prefix, real, layout, spec, scenario, version, controller, tr, sig=None, tunable=()) -> str:
    P = prefix
    k = layout.constants()
    cmd = spec.prefilter
    names = scenario.plant.state_names
    read = spec.read_signals(names)
    ref = bool(sig is not None and sig.ref)
    what = (
        f"the plant's physical state in the order {', '.join(names)}"
        if len(read) == len(names)
        else f"only the measured signals, in this order: {', '.join(names[i] for i in read)}"
    )
    ref0, refk = (f", const {P}_real_t ref0[{P}_NREF]", f", const {P}_real_t ref[{P}_NREF]") if ref else ("", "")
    return f"""/* {P}.h: {controller.upper()} controller exported by dobtsmc {version}; do not edit (re-export instead).
 * Scenario: {scenario.name}.  Sample period {spec.Ts!r} s.
 *
 * Use: P_init once with the first measurement, then P_step once per sample:
 *   y (measured at t_k, {what})
 *   -> u_k, to be held over [t_k, t_k+1).  The state struct is the caller's: two instances
 *   run side by side.  A NaN or infinite y propagates into u and the state: check
 *   isfinite(u) and keep the last good u (or stop) in the caller.
{_signals_note(sig)}{_reference_note(P, spec, scenario, ref)} */
#ifndef {P.upper()}_H
#define {P.upper()}_H

#include <stdint.h>

typedef {real} {P}_real_t;
#define {P}_NY {len(read)}
#define {P}_TS {tr.float_literal(spec.Ts)}
{_index_macros(P, sig)}{f"#define {P}_NREF {spec.n + 1}  /* ref = r, r', ..., r^({spec.n}) of x1 at t_k (reference.source = input) */{chr(10)}" if ref else ""}{f"#define {P}_HAS_COMMAND 1  /* a steps reference: the command input of {P}_set_command */{chr(10)}" if cmd else ""}
typedef struct {{
    {P}_real_t s[{k["S_SIZE"]}];  /* observers, Remark-3 integral, u_n, v, sgn, sigma estimate, {"prefilter, " if cmd else ""}h ring buffer */
    int64_t k;                   /* sample counter: t_k = k * {P}_TS */
{f"    {P}_real_t cmd;              /* the step command c, held (0 after {P}_init) */{chr(10)}" if cmd else ""}    {P}_real_t p[{k["P_SIZE"]}];  /* the kernel's parameters: the exported ones ({P}_init) or tuned ({P}_init_params) */
}} {P}_state_t;

void {P}_init({P}_state_t *s, const {P}_real_t y0[{P}_NY]{ref0});  /* start from the first measurement (Remark 4) */
{P}_real_t {P}_step({P}_state_t *s, const {P}_real_t y[{P}_NY]{refk});  /* y measured at t_k -> u_k; advances to t_k+1 */
{f"void {P}_set_command({P}_state_t *s, {P}_real_t cmd);  /* the command from the next {P}_step on (held) */{chr(10)}" if cmd else ""}{tunables_header(P, tr, tunable, ref) if tunable else ""}
#endif
"""


def _signals_note(sig) -> str:
    """The header's lines naming the signals by the plant's names, with their units (none: nothing)."""
    if sig is None:
        return ""
    ys = ", ".join(f"{x.name} [{x.unit}]" for x in sig.y)
    out = f" *\n * Signals (the plant's names, docs/deploy.md): y = {ys}; u = {sig.u.name} [{sig.u.unit}]\n"
    if sig.ref:
        out += " *   ref = " + ", ".join(f"{x.name} [{x.unit}]" for x in sig.ref) + "\n"
    return out


def _index_macros(P: str, sig) -> str:
    """``#define P_Y_<name> <index>`` for each measured signal (none without the names)."""
    if sig is None:
        return ""
    return "".join(f"#define {P}_Y_{x.name} {j}  /* {x.label} [{x.unit}] */\n" for j, x in enumerate(sig.y))


def _reference_note(P: str, spec, scenario, external: bool = False) -> str:
    """The header's lines on the reference (none: nothing, the header of a regulation export as before)."""
    if external:
        return (
            f" *\n * Reference (tracking, e_i = x_i - r^(i-1)) as an input: ref[0..{spec.n}] = r, r', ..., r^({spec.n}) of x1\n"
            f" *   at t_k, passed to every {P}_step (and its value at t_0 to {P}_init).\n"
        )
    if spec.reference == "expression":
        r = scenario.sections.reference.r.replace("*/", "* /")
        return (
            f" *\n * Reference (tracking, e_i = x_i - r^(i-1)): r(t) = {r} (reference.r) with its {spec.n} derivatives,\n"
            f" *   computed inside at t_k = k * {P}_TS (t = 0 at {P}_init); nothing to pass.\n"
        )
    if spec.reference == "steps":
        return (
            f" *\n * Reference (tracking, e_i = x_i - r^(i-1)): a step command c through the order-{spec.n + 1} prefilter\n"
            f" *   w^{spec.n + 1} / (s + w)^{spec.n + 1}, w = {spec.ref_bandwidth!r} rad/s, run inside: call {P}_set_command(s, c)\n"
            f" *   whenever c changes (before the {P}_step of the sample it applies to); c = 0 after {P}_init.\n"
        )
    return ""


def _value_text(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    return repr(list(x)) if isinstance(x, tuple) else repr(x) if isinstance(x, float) else str(x)


def _gains_comment(spec, scenario) -> str:
    """One line per parameter row (:data:`dobtsmc.controllers.params.PARAMS`): its key and the value baked in."""
    lines = [f"kind = {spec.kind}"]
    for p in PARAMS:
        value = getattr(spec, p.field)
        if p.field == "channels":  # stored 0-based, configured 1-based
            value = [i + 1 for i in value]
        lines.append(f"{p.key} = {_value_text(value)}")
    if scenario.plant.kind == "physical":
        lines.append(f"plant nominal parameters = {np.asarray(scenario.pn).tolist()}")
    elif scenario.plant.params:  # a canonical plant's f and g read them as the constants PREFIX_PLANT_<name>
        pn = np.atleast_1d(np.asarray(scenario.pn, dtype=np.float64))
        lines.append(
            "plant nominal parameters (the model f and g use) = "
            + ", ".join(
                f"{q.name} = {float(v)!r}{'' if q.unit == '1' else ' ' + q.unit}"
                for q, v in zip(scenario.plant.params, pn)
            )
        )
    lines.append(f"plant model = {scenario.plant.model_id}")
    return "\n".join(f" *   {ln}" for ln in lines)


def c_source(
    *,
    prefix,
    real,
    layout,
    spec,
    scenario,
    version,
    controller,
    tr,
    defines,
    functions,
    init,
    step,
    reference=None,
    sig=None,
    tunable=(),
    fixed=(),
    helpers=None,
) -> str:
    P = prefix
    k = layout.constants()
    pnames = layout.param_names()
    params = spec.params()
    pn = np.atleast_1d(np.asarray(scenario.pn, dtype=np.float64))
    rows = "\n".join(f"    {tr.float_literal(v)},  /* {name} */" for name, v in zip(pnames, params))
    defs = "\n".join(
        f"#define {name} {tr.float_literal(v) if isinstance(v, float) else v}" for name, v in defines.items()
    )
    external = bool(sig is not None and sig.ref)
    tuned = tunables_c(P, tr, spec, tunable, fixed, helpers or {}) if tunable else ""
    read = spec.read_signals(scenario.plant.state_names)
    return f"""/* {P}.c: {controller.upper()} controller exported by dobtsmc {version}; do not edit (re-export instead).
 * Translated from the kernel's Python source (dobtsmc/controllers/core.py, observers/, _math.py
 * and the plant's nominal model), the same functions the simulator compiles.
 * Gains baked in from the resolved scenario '{scenario.name}':
{_gains_comment(spec, scenario)}
 * C99; only <math.h>, <stdint.h>, <stddef.h>; no malloc, no recursion, no mutable globals.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "{P}.h"

/* the kernel's array layout (dobtsmc/controllers/layout.py) */
{layout.c_constants(P)}
{defs}

static const {P}_real_t {P}_params[{k["P_SIZE"]}] = {{
{rows}
}};
static const {P}_real_t {P}_pn[{pn.size}] = {{{_array(pn, tr)}}};

{chr(10).join(functions)}
{reference or ""}{tuned}{_entry_points(P, spec, tr, init, step, read, layout.ny, external, bool(tunable))}"""


def _full_measurement(P: str, y: str, read: tuple, ny: int) -> tuple:
    """``(declaration, name)``: the kernel takes the plant's ``ny`` physical signals; a controller that reads
    fewer (a sensor set, output feedback) is given its ``P_NY`` measured ones, put in a zero-filled full vector
    (the rest is never read, as the step API does).  Every signal read: ``y`` itself, no code."""
    if len(read) == ny:
        return "", y
    fill = "".join(f"\n    yp[{i}] = {y}[{j}];" for j, i in enumerate(read))
    return (
        f"\n    {P}_real_t yp[{ny}] = {{0}};  /* the kernel's full measurement; unmeasured entries never read */{fill}",
        "yp",
    )


def _reference_code(P: str, spec, zero: str, external: bool) -> tuple:
    """``(ref0, ref, at_init, at_step)``: the reference's parameters of ``P_init`` / ``P_step`` and the code that
    writes it into ``w`` at init and at a step (see :func:`_entry_points`)."""
    if external:
        ref0, ref = f", const {P}_real_t ref0[{P}_NREF]", f", const {P}_real_t ref[{P}_NREF]"
        at_init = f"\n    for (j = 0; j < {P}_NREF; ++j) w[{P}_W_REF + j] = ref0[j];  /* r..r^(n) at t0, given */"
        at_step = f"\n    for (j = 0; j < {P}_NREF; ++j) w[{P}_W_REF + j] = ref[j];  /* r..r^(n) at t_k, given */"
        return ref0, ref, at_init, at_step
    if spec.reference == "expression":
        return (
            "",
            "",
            f"\n    {P}_k_reference({zero}, w);  /* r..r^(n) at t0 = 0 */",
            f"\n    {P}_k_reference(t, w);  /* r..r^(n) at t_k */",
        )
    if spec.reference == "steps":
        return (
            "",
            "",
            "  /* the prefilter at rest: r..r^(n) = 0 */",
            f"\n    w[{P}_W_CMD] = s->cmd;  /* the prefilter's input */",
        )
    return "", "", "", ""


def _entry_points(P: str, spec, tr, init: str, step: str, read: tuple, ny: int, external: bool, tuned: bool) -> str:
    """``P_init``, ``P_step`` (and ``P_set_command``, ``P_init_params``, ``P_set_params``): the kernel's ``init``
    and ``step`` with the reference, on the parameters ``s->p``.

    Regulation: ``w[W_REF:]`` is never read (:func:`~dobtsmc.export.cgen.fold_reference`).  An expression
    reference: ``P_k_reference`` writes ``r..r^(n)`` at ``t`` (0 at init, ``k Ts`` at a step) into
    ``w[W_REF:]`` as the step API does.  The reference as an input (``external``): the caller's ``ref0`` /
    ``ref`` go there.  A steps reference: the held command goes to ``w[W_CMD]``; the kernel's prefilter (state
    ``S_PRE``, at rest at 0 after init) makes ``r..r^(n)`` of it.
    """
    zero = tr.float_literal(0.0)
    ref0, ref, at_init, at_step = _reference_code(P, spec, zero, external)
    w_step = f"{P}_real_t w[{P}_W_SIZE] = {{0}};  /* scratch; w[W_REF:] the reference r..r^(n) */"
    if not spec.tracking:
        w_step = f"{P}_real_t w[{P}_W_SIZE];"
    jdecl = "\n    int j;" if external else ""
    full0, y0 = _full_measurement(P, "y0", read, ny)
    full, y = _full_measurement(P, "y", read, ny)
    args0 = ", ref0" if external else ""
    out = f"""static void {P}_k_start({P}_state_t *s, const {P}_real_t y0[{P}_NY]{ref0})
{{
    {P}_real_t xm[{P}_N_X];
    {P}_real_t w[{P}_W_SIZE] = {{0}};{jdecl}{at_init if spec.tracking else "  /* no reference (regulation): not read */"}{full0}
    {init}(s->p, {P}_pn, s->s, {y0}, xm, w);
    s->k = 0;{f"{chr(10)}    s->cmd = {zero};" if spec.prefilter else ""}
}}

void {P}_init({P}_state_t *s, const {P}_real_t y0[{P}_NY]{ref0})
{{
    int i;
    for (i = 0; i < {P}_P_SIZE; ++i) s->p[i] = {P}_params[i];  /* the exported parameters */
    {P}_k_start(s, y0{args0});
}}
"""
    if tuned:
        out += _tuning_entry_points(P, ref0, args0)
    out += f"""
{P}_real_t {P}_step({P}_state_t *s, const {P}_real_t y[{P}_NY]{ref})
{{
    {P}_real_t xm[{P}_N_X];
    {w_step}
    {P}_real_t ds[{P}_S_NC];{jdecl}{full}
    const {P}_real_t t = ({P}_real_t)s->k * {P}_TS;{at_step}
    const {P}_real_t u = {step}(s->p, {P}_pn, s->s, t, {y}, {zero}, xm, w, ds);
    s->k += 1;
    return u;
}}
"""
    if spec.prefilter:
        out += f"""
void {P}_set_command({P}_state_t *s, {P}_real_t cmd)
{{
    s->cmd = cmd;
}}
"""
    return out


def _tuning_entry_points(P: str, ref0: str, args0: str) -> str:
    """``P_init_params`` and ``P_set_params``: the tuned parameters (``P_k_tune``) into ``s->p``, or the code of
    the first refused value with ``s`` as it was."""
    return f"""
int {P}_init_params({P}_state_t *s, const {P}_real_t y0[{P}_NY]{ref0}, const {P}_params_t *params)
{{
    {P}_real_t p[{P}_P_SIZE];
    int i;
    const int bad = {P}_k_tune(params, p);
    if (bad != 0) return bad;  /* refused: s as it was */
    for (i = 0; i < {P}_P_SIZE; ++i) s->p[i] = p[i];
    {P}_k_start(s, y0{args0});
    return 0;
}}

int {P}_set_params({P}_state_t *s, const {P}_params_t *params)
{{
    {P}_real_t p[{P}_P_SIZE];
    int i;
    const int bad = {P}_k_tune(params, p);
    if (bad != 0) return bad;  /* refused: s as it was */
    for (i = 0; i < {P}_P_SIZE; ++i) s->p[i] = p[i];  /* from the next step on */
    return 0;
}}
"""


def test_source(prefix: str, ny: int, command: bool = False, nref: int = 0) -> str:
    """The replay program; ``command``: the vectors' ``r_cmd`` (before ``u``) to ``P_set_command`` before each
    ``P_step``; ``nref``: their ``r..r^(n)`` (``nref`` columns before ``u``) to ``P_init`` and each ``P_step``."""
    P, read_cmd = prefix, "cmd = strtod(p, &e); p = e + 1; " if command else ""
    if nref:
        read_cmd += f"for (j = 0; j < {nref}; ++j) {{ rv[j] = strtod(p, &e); p = e + 1; ref[j] = ({P}_real_t)rv[j]; }}\n        "
    arg = ", ref" if nref else ""
    set_cmd = (
        f"\n            {P}_set_command(&a, ({P}_real_t)cmd); {P}_set_command(&b, ({P}_real_t)cmd);" if command else ""
    )
    return f"""/* {P}_test.c: replay {P}_vectors.csv through {P}_step; prints one JSON line.
 * Usage: ./{P}_test [{P}_vectors.csv] [replay.csv]   (replay.csv: the u computed here, one per line)
 * Runs two instances side by side (the second must equal the first).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "{P}.h"

int main(int argc, char **argv)
{{
    const char *path = argc > 1 ? argv[1] : "{P}_vectors.csv";
    FILE *f = fopen(path, "r");
    FILE *o = argc > 2 ? fopen(argv[2], "w") : NULL;
    char line[4096];
    {P}_state_t a, b;
    {P}_real_t y[{P}_NY];{f"{chr(10)}    {P}_real_t ref[{nref}];{chr(10)}    double rv[{nref}];" if nref else ""}
    double t, ug, {"cmd, " if command else ""}maxdiff = 0.0, maxu = 0.0, v[{ny}];
    long n = 0, twin = 0;
    if (f == NULL || (argc > 2 && o == NULL)) {{
        fprintf(stderr, "cannot open %s\\n", f == NULL ? path : argv[2]);
        return 2;
    }}
    if (fgets(line, sizeof line, f) == NULL) return 2; /* header */
    while (fgets(line, sizeof line, f) != NULL) {{
        char *p = line, *e;
        int j;
        t = strtod(p, &e); p = e + 1;
        for (j = 0; j < {ny}; ++j) {{ v[j] = strtod(p, &e); p = e + 1; y[j] = ({P}_real_t)v[j]; }}
        {read_cmd}ug = strtod(p, &e);
        if (n == 0) {{ {P}_init(&a, y{arg}); {P}_init(&b, y{arg}); }}
        {{{set_cmd}
            const double u = (double){P}_step(&a, y{arg});
            const double u2 = (double){P}_step(&b, y{arg});
            if (u != u2) ++twin;
            if (fabs(u - ug) > maxdiff || isnan(u)) maxdiff = isnan(u) ? HUGE_VAL : fabs(u - ug);
            if (fabs(ug) > maxu) maxu = fabs(ug);
            if (o != NULL) fprintf(o, "%.17g\\n", u);
        }}
        ++n;
    }}
    (void)t;
    fclose(f);
    if (o != NULL) fclose(o);
    printf("{{\\"samples\\": %ld, \\"max_abs_diff\\": %.17g, \\"max_abs_u\\": %.17g, \\"twin_mismatch\\": %ld}}\\n",
           n, maxdiff, maxu, twin);
    return 0;
}}
"""


def makefile(prefix: str) -> str:
    P = prefix
    return f"""# Build and replay the exported controller (ISO C99: no FMA contraction, same bits as the simulator).
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic

{P}_test: {P}.c {P}_test.c {P}.h
\t$(CC) $(CFLAGS) -o $@ {P}.c {P}_test.c -lm

run: {P}_test
\t./{P}_test {P}_vectors.csv

clean:
\trm -f {P}_test

.PHONY: run clean
"""

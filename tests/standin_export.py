"""A hand-written stand-in for the output of ``dobtsmc export`` (same C interface, trivial law).

Used by tests/export/test_fmu.py (as a fixture) and by benchmarks/bench_export.py and
bench_embedded.py when ``dobtsmc.export.export_controller`` is not there yet.  Writes
``P.h``, ``P.c``, ``P_vectors.csv`` (header ``t,x1,x2,u``, ``%.17g``) and ``P_test.c``
into a folder, with the interface of the real export::

    P_init(s, y0): z = y0[0], k = 0
    P_step(s, y):  u = -y[0] - y[1] - z;  z += 0.05 (y[0] - z);  k += 1;  return u

The golden vectors are a closed loop with a double integrator (exact ZOH at Ts), the law
evaluated in Python with the same operations in the same order (``numpy.float32`` for
``precision="single"``), so the C code must reproduce ``u`` to the last bit.
"""

from __future__ import annotations

import os

import numpy as np

TS = 1e-3
N = 3000
X0 = (1.0, -1.0)
NAMES = ("x1", "x2")

_H = """#ifndef {P}_H
#define {P}_H
#include <stdint.h>
typedef {real} {P}_real_t;
#define {P}_NY 2
#define {P}_TS {ts!r}
typedef struct {{ {P}_real_t z; uint32_t k; }} {P}_state_t;
void {P}_init({P}_state_t *s, const {P}_real_t y0[{P}_NY]);
{P}_real_t {P}_step({P}_state_t *s, const {P}_real_t y[{P}_NY]);
#endif
"""

_C = """#include "{P}.h"
void {P}_init({P}_state_t *s, const {P}_real_t y0[{P}_NY]) {{ s->z = y0[0]; s->k = 0u; }}
{P}_real_t {P}_step({P}_state_t *s, const {P}_real_t y[{P}_NY]) {{
    {P}_real_t u = -y[0] - y[1] - s->z;
    s->z = s->z + {gain} * (y[0] - s->z);
    s->k += 1u;
    return u;
}}
"""

_TEST = r"""/* Replays {P}_vectors.csv (or argv[1]) and prints the largest |u - u_golden|. */
#include <math.h>
#include <stdio.h>
#include "{P}.h"
int main(int argc, char **argv) {{
    const char *path = argc > 1 ? argv[1] : "{P}_vectors.csv";
    FILE *f = fopen(path, "r");
    char line[1024];
    double t, y[{P}_NY], ug, worst = 0.0;
    {P}_real_t yr[{P}_NY];
    {P}_state_t s;
    long n = 0;
    if (f == NULL || fgets(line, sizeof line, f) == NULL) {{ fprintf(stderr, "cannot read %s\n", path); return 2; }}
    while (fscanf(f, "%lf,%lf,%lf,%lf", &t, &y[0], &y[1], &ug) == 4) {{
        yr[0] = ({P}_real_t)y[0]; yr[1] = ({P}_real_t)y[1];
        if (n == 0) {P}_init(&s, yr);
        double d = fabs((double){P}_step(&s, yr) - ug);
        if (d > worst) worst = d;
        ++n;
    }}
    fclose(f);
    printf("%ld samples, max |u - u_golden| = %.3g\n", n, worst);
    return worst == 0.0 ? 0 : 1;
}}
"""


def _law(precision: str):
    real = np.float64 if precision == "double" else np.float32
    gain = real(0.05)

    def init(y0):
        return {"z": real(y0[0]), "k": 0}

    def step(s, y):
        y0, y1 = real(y[0]), real(y[1])
        u = -y0 - y1 - s["z"]
        s["z"] = s["z"] + gain * (y0 - s["z"])
        s["k"] += 1
        return float(u)

    return init, step


def golden_vectors(precision: str = "double", n: int = N, ts: float = TS) -> np.ndarray:
    """Rows ``[t, x1, x2, u]`` of the stand-in closed loop (``u`` as the C law computes it)."""
    init, step = _law(precision)
    x1, x2 = X0
    rows = np.empty((n, 4))
    s = init((x1, x2))
    for k in range(n):
        u = step(s, (x1, x2))
        rows[k] = (k * ts, x1, x2, u)
        x1, x2 = x1 + ts * x2 + 0.5 * ts * ts * u, x2 + ts * u
    return rows


def write_vectors(path: str, rows: np.ndarray, names=NAMES) -> None:
    with open(path, "w") as fh:
        fh.write(",".join(["t", *names, "u"]) + "\n")
        for r in rows:
            fh.write(",".join(f"{v:.17g}" for v in r) + "\n")


def write_standin(out: str, prefix: str = "dobtsmc", precision: str = "double", n: int = N) -> str:
    """Write the stand-in export into ``out``; returns ``out``."""
    if precision not in ("double", "single"):
        raise ValueError(f"precision = {precision!r}: must be double or single")
    os.makedirs(out, exist_ok=True)
    real, gain = ("double", "0.05") if precision == "double" else ("float", "0.05f")
    files = {
        f"{prefix}.h": _H.format(P=prefix, real=real, ts=TS),
        f"{prefix}.c": _C.format(P=prefix, gain=gain),
        f"{prefix}_test.c": _TEST.format(P=prefix),
    }
    for name, text in files.items():
        with open(os.path.join(out, name), "w") as fh:
            fh.write(text)
    write_vectors(os.path.join(out, f"{prefix}_vectors.csv"), golden_vectors(precision, n))
    return out

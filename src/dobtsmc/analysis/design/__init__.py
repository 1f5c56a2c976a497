"""``dobtsmc design SCENARIO --out DIR``: from the plant and one wish, a complete design verified by runs.

From the plant (its nominal model, ``plant.variance``, the disturbance expressions, the sensors, ``sim.dt``,
the input limit) and one wish (``design.bandwidth`` or ``design.settle_time``; by default the plant's own time
scale and the sampling, :func:`dobtsmc.controllers.bandwidth.default_bandwidth`), :mod:`.propose` tries
candidate designs (the bandwidth, ``alpha_n``, ``T``, the Kalman estimator's bandwidth, eq. (32)'s matched
compensation; every other key from the formulas of
:mod:`dobtsmc.controllers.bandwidth`), raises each one's switching gain to its own true-state bound, and
verifies the best by runs of all three controllers over the robustness set (:mod:`.runs`: the scenario's
plant and ``design.robust_samples`` random plants over ``plant.variance``).  :mod:`.write` gives
``design.toml`` and ``design.md``.  A ``--set`` of a design key pins it (the search leaves it as given).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

from .propose import Candidate, propose, variants
from .runs import Row, acceptable, robust_plants

__all__ = ["Candidate", "DesignResult", "Row", "acceptable", "design_scenario", "limits_of", "robust_plants"]


@dataclass
class DesignResult:
    """What :func:`design_scenario` found: the chosen :class:`.propose.Candidate`, its verification ``rows``,
    whether every one is acceptable (``ok``), the folder written and the seconds it took."""

    candidate: Candidate
    rows: list
    ok: bool
    out: str
    seconds: float

    def summary(self) -> str:
        """The one line ``dobtsmc design`` prints: the design, how many verification runs are ok, where it went."""
        from .propose import describe

        c = self.candidate
        return (
            f"design: {describe(c)}, gain = {c.values['controller.gain']:.4g}; "
            f"{sum(r.status == 'ok' for r in self.rows)} of {len(self.rows)} verification runs ok; wrote {self.out} "
            f"(design.toml, design.md) in {self.seconds:.0f} s"
        )

    def problems(self) -> list:
        """One line per verification run that is not ok (what ``dobtsmc design`` prints on stderr)."""
        return [f"dobtsmc: {r.controller} on {r.plant}: {r.status}: {r.reason}" for r in self.rows if r.status != "ok"]

    def exit_code(self) -> int:
        """0 when every verification run is ok and slides, else the worst run's status code (4 when every run
        finished but one does not slide: :mod:`dobtsmc.status`)."""
        from ...status import LOST, exit_code

        code = exit_code(r.status for r in self.rows)
        return code if code or self.ok else exit_code([LOST])


def design_scenario(source, sets=(), out: str = "design", log=None) -> DesignResult:
    """Propose and verify a design for scenario ``source`` (a TOML file), write ``out/design.toml`` and
    ``out/design.md`` (:mod:`dobtsmc.outdir`'s rule: a new or empty folder)."""
    from ...outdir import OutputFolder
    from ...scenario import load_scenario, parse_set, resolve
    from ...scenario.defaults import design_inputs
    from .write import design_markdown, design_toml

    start = time.perf_counter()
    sets = [parse_set(s) if isinstance(s, str) else tuple(s) for s in sets]
    data = resolve(source, sets)
    sc0 = load_scenario(data)
    inp = design_inputs(data)
    wished = sc0.sections.design.bandwidth > 0 or sc0.sections.design.settle_time > 0
    if wished:
        _within_sampling(sc0.sections.design, inp)
    plants = robust_plants(sc0.sections)
    with OutputFolder(out, "design") as folder:
        cand, rows, tried = propose(source, sets, data, inp, plants, wished, log, variants(sc0, sets))
        from .propose import load

        sc = load(source, sets, cand.values)
        secs = time.perf_counter() - start
        with open(folder.path("design.toml"), "w") as fh:
            fh.write(design_toml(sc.data, folder.out, str(source)))
        with open(folder.path("design.md"), "w") as fh:
            fh.write(design_markdown(str(source), inp, cand, rows, tried, limits_of(sc, rows, cand), secs))
    ok = bool(rows) and all(acceptable(r) for r in rows)
    return DesignResult(cand, rows, ok, os.fspath(folder.out), time.perf_counter() - start)


def _within_sampling(design, inp: dict) -> None:
    """Refuse a wish whose bandwidth w has w Ts beyond the sampling check's fail line (no sampled design there)."""
    from ...controllers import bandwidth as bw
    from ...errors import ConfigError
    from ..check.sampling import SAMPLING_FAIL

    top = SAMPLING_FAIL / inp["dt"]
    if inp["omega"] > top:
        key = inp["omega_source"]
        raise ConfigError(
            key,
            design.bandwidth if key == "design.bandwidth" else design.settle_time,
            f"gives the bandwidth w = {inp['omega']:.4g} rad/s, above {SAMPLING_FAIL:g} / sim.dt = {top:.4g} rad/s "
            f"(the sampling check's fail line: no sampled design there; the design's own candidates stay within "
            f"0.1 / sim.dt = {bw.sampling_limit(inp['dt']):.4g} rad/s)",
        )


def limits_of(sc, rows: list, cand: Candidate) -> list:
    """What limits the result, one line each: the sensors' resolution against the window error, the input
    limit against the control's peak, the bandwidth against the sampling."""
    from ...controllers import bandwidth as bw

    out = []
    dob = [r.window for r in rows if r.controller == "dobtsmc"]
    err = next(
        (r.window for r in rows if r.controller == "dobtsmc" and r.plant == "scenario"), min(dob, default=math.nan)
    )
    q = float(sc.quantum[0]) if len(sc.quantum) else 0.0
    if q > 0:
        out.append(
            f"sensor resolution: x1's quantum {q:.4g} against the DOBTSMC window error {err:.4g} on the scenario's plant "
            f"({err / q:.2g} quanta)"
        )
    lim = float(sc.spec("dobtsmc").u_limit)
    out.append(f"actuator: plant.u_limit = {lim:.4g}" if lim > 0 else "actuator: no input limit declared")
    gain = float(cand.values["controller.gain"])
    short = [r.plant for r in rows if r.controller == "dobtsmc" and r.need > gain]
    if short:
        out.append(
            f"switching gain: {gain:.4g} is below the true-state rho + T phi on {len(short)} of "
            f"{sum(r.controller == 'dobtsmc' for r in rows)} plants ({', '.join(short)}): raising it to cover them "
            "made the worst window error larger (the sampled bound grows with the gain on a plant off its model)"
        )
    ws = bw.sampling_limit(sc.dt)
    out.append(f"sampling: w = {cand.omega:.4g} rad/s against 0.1 / Ts = {ws:.4g} rad/s ({cand.omega / ws:.2g})")
    return out

"""Section 4.2 measured: the EHA runs behind every claim (the deployable default, the same in the
continuous mode, the idealised reference, the readings the paper leaves open, noise seeds, parameter
variations) and their statistics.

Which mode ("judged as deployed"): the **deployable** runs are the built-in ``eha``
scenario with :data:`DEPLOYED_SETS` (``sim.observer = "discrete"``: the observer updated at the
samples from the held measurement, as the step API, the exported C and the FMU run it); every
alternative below varies that.  The **continuous** runs are the built-in scenario as shipped
(the observer integrated with the plant in the RK4 stages, the paper's Simulink block: the
scenario's default, kept for the paper's reproduction), measured beside the deployable ones.
The **idealised** reference (the former default: exact sign, no limit, common gain) is continuous.

Nothing here judges; :mod:`.eha_claims` does.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.metrics import default_window, settle_dwell, settle_time
from ..errors import SimulationDiverged
from ..plants import eha as eha_plant
from ..controllers.spec import ControllerSpec
from ..scenario import Scenario, load_scenario
from ..sim.engine import simulate

__all__ = [
    "PRINTED_ALPHA",
    "PAPER_C",
    "FIGURES",
    "MC_SEEDS",
    "SEEDS",
    "FAIL_BAND",
    "DEPLOYED_SETS",
    "CONTINUOUS_SETS",
    "stats",
    "band_stats",
    "Runs",
    "idealised_sets",
    "sign_text",
    "Measured",
    "declare",
    "measured",
    "measure",
]

PRINTED_ALPHA = [1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0]  # alpha1, alpha2, alpha3 as printed in Sec. 4.2
PAPER_C = [315.6, 500.0, 270.0]
FIGURES = (
    "fig8_position.png",
    "fig9_velocity.png",
    "fig10_x3_d1.png",
    "fig11_control.png",
    "fig12_estimation_error.png",
    "fig13_pressures.png",
)
MC_SEEDS = 20  # random parameter variations for the gain choice
SEEDS = (0, 1, 2, 3, 4)  # noise seeds for the tolerance check
FAIL_BAND = 5e-3  # a run "leaves the band" if |x1| > 5 mm in the window (> ESOSMC's whole band)
DEPLOYED_SETS = ("sim.observer=discrete",)  # the built-in eha -> the deployable default (the mode C and FMU run)
CONTINUOUS_SETS = ("sim.observer=continuous",)  # back to the scenario's default mode (the paper's Simulink block)


# ----------------------------------------------------------------------------- measurement
def stats(result) -> dict:
    """The numbers the claims need, from one run (SI units; half-widths are max |.|)."""
    t = result.t
    w0, w1 = default_window(result.sections, float(t[-1]))
    m = (t >= w0) & (t <= w1)
    x1, x2, x3, d1, u = (result[k] for k in ("x1", "x2", "x3", "d1", "u"))
    P1, P2, xp = result["plant_P1"], result["plant_P2"], result["plant_x"]
    s = {
        "window": (w0, w1),
        "x1_band": (float(x1[m].min()), float(x1[m].max())),
        "x1_hw": float(np.abs(x1[m]).max()),
        "x2_hw": float(np.abs(x2[m]).max()),
        "u_hw": float(np.abs(u[m]).max()),
        "x2_peak": float(np.abs(x2).max()),  # whole run: the transient peak
        "u_peak": float(np.abs(u).max()),
        "x_max": float(np.abs(xp).max()),
        "P1": (float(P1.min()), float(P1.max())),
        "P2": (float(P2.min()), float(P2.max())),
        "p1_below_p2": bool(np.all(P1 < P2)),
        "p1_below_p2_frac": float(np.mean(P1 < P2)),
        "pressures_in_range": bool(
            P1.min() >= eha_plant.P_MIN
            and P2.min() >= eha_plant.P_MIN
            and P1.max() <= eha_plant.P_MAX
            and P2.max() <= eha_plant.P_MAX
        ),
        "corr_x3_d1": float(np.corrcoef(x3[m], d1[m])[0, 1]),
        "mirror_resid": float(np.sqrt(np.mean((x3[m] + d1[m]) ** 2)) / np.sqrt(np.mean(d1[m] ** 2))),
        "d1_hw": float(np.abs(d1[m]).max()),
        "err_hw": None,
        "settle_s": settle_time(t, x1, result.sections.metrics.settle_band, dwell=settle_dwell(result.sections)),
        "diverged": False,
    }
    if "d1_hat" in result:
        e = result["d1_hat"] - d1
        s["err_hw"] = float(np.abs(e[m]).max())
        s["err_rms"] = float(np.sqrt(np.mean(e[m] ** 2)))
    return s


def band_stats(result) -> dict:
    """The part of :func:`stats` the parameter variations need: the x1 half-width over the window (and the flag)."""
    t = result.t
    w0, w1 = default_window(result.sections, float(t[-1]))
    m = (t >= w0) & (t <= w1)
    return {"window": (w0, w1), "x1_hw": float(np.abs(result["x1"][m]).max()), "diverged": False}


def _diverged_stats(exc):
    """Stand-in statistics of a run that diverged: every band infinite, every check failed."""
    inf, nan = math.inf, math.nan
    return {
        "diverged": True,
        "why": str(exc),
        "window": (nan, nan),
        "x1_band": (-inf, inf),
        "x1_hw": inf,
        "x2_hw": inf,
        "u_hw": inf,
        "x2_peak": inf,
        "u_peak": inf,
        "x_max": nan,
        "P1": (nan, nan),
        "P2": (nan, nan),
        "p1_below_p2": False,
        "p1_below_p2_frac": nan,
        "pressures_in_range": False,
        "corr_x3_d1": nan,
        "mirror_resid": nan,
        "d1_hw": nan,
        "err_hw": inf,
        "err_rms": inf,
        "settle_s": nan,
    }


@functools.lru_cache(maxsize=4)
def _deployed_base(source: str = "eha") -> Scenario:
    """The deployable default (``source``, the built-in ``eha`` or a scenario building on it, + DEPLOYED_SETS), loaded
    once per process."""
    return load_scenario(source, list(DEPLOYED_SETS))


def _stats_job(job) -> dict:
    """One closed loop ``(controller, sets, light, source)`` varying the deployable default of ``source`` -> its
    :func:`stats` (``light``: :func:`band_stats`); a pool job."""
    controller, sets, light, source = job
    base = _deployed_base(source)
    try:
        res = simulate(base.replace(list(sets)) if sets else base, controller)
    except SimulationDiverged as exc:
        return _diverged_stats(exc)
    return band_stats(res) if light else stats(res)


class _Pending:
    """A run queued by :meth:`Runs.run`: the index of its job, replaced by its stats in :meth:`Runs.resolve`."""

    def __init__(self, index: int):
        self.index = index


class Runs:
    """Closed loops of the EHA scenario: ``keep`` runs now, here (the figures need the whole result); every
    other run is queued and returns a placeholder that :meth:`resolve` fills.

    ``workers``: 1 runs the queue here at :meth:`resolve`; ``None`` (the usable cores) or N > 1 starts a
    process pool at the first queued run and submits each run at once, so the pool works while this process
    does the kept runs and draws the figures; a map-like callable ``workers(func, iterable)`` runs the queue at
    :meth:`resolve`.  Use it as a context manager: leaving on an exception (Ctrl-C) stops the pool at once.
    The numbers do not depend on ``workers``.
    """

    def __init__(self, progress, workers=1, source: str = "eha"):
        self.progress = progress or (lambda msg: None)
        self.source = source
        self.base = _deployed_base(source)  # the deployable default: every ``sets`` vary it
        self.workers = workers
        self.kept = {}
        self.jobs = []
        self.futures = []
        self.count = 0
        self._pool = None

    def __enter__(self) -> "Runs":
        return self

    def __exit__(self, kind, exc, tb) -> None:
        self.close(abort=kind is not None)

    def scenario(self, sets=()) -> Scenario:
        return self.base.replace(list(sets)) if sets else self.base

    def run(self, controller, sets=(), keep=None, light=False) -> "dict | _Pending":
        """One closed loop: its :func:`stats` (``light``: :func:`band_stats`), or a placeholder if queued."""
        self.count += 1
        if not keep:
            job = (controller, tuple(sets), light, self.source)
            self.jobs.append(job)
            pool = self._executor()
            if pool is not None:
                self.futures.append(pool.submit(_stats_job, job))
            return _Pending(len(self.jobs) - 1)
        try:
            res = simulate(self.scenario(sets), controller)
        except SimulationDiverged as exc:
            return _diverged_stats(exc)
        self.kept[keep] = res
        return stats(res)

    def _executor(self):
        """The process pool (started at the first queued run), or None when the queue runs at :meth:`resolve`."""
        if self._pool is None and not callable(self.workers):
            from ..analysis.study.executors import cores, mp_context, refuse_in_worker_import, start_forkserver
            from ..analysis.study.worker import worker_init

            if (cores() if self.workers is None else int(self.workers)) > 1:
                from concurrent.futures import ProcessPoolExecutor

                refuse_in_worker_import()  # an unguarded script run again by a worker: one clear error, as for sweeps
                ctx = mp_context()
                start_forkserver(ctx)
                n = cores() if self.workers is None else int(self.workers)
                self._pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=worker_init)
        return self._pool

    def resolve(self, tree: dict) -> dict:
        """Wait for (or run) the queued jobs and return ``tree`` (dicts and lists) with every placeholder filled."""
        if self.futures:
            results = [f.result() for f in self.futures]
        elif callable(self.workers):
            results = list(self.workers(_stats_job, self.jobs))
        else:
            results = [_stats_job(j) for j in self.jobs]
        self.close()
        self.jobs, self.futures = [], []

        def fill(x):
            if isinstance(x, _Pending):
                return results[x.index]
            if isinstance(x, dict):
                return {k: fill(v) for k, v in x.items()}
            return [fill(v) for v in x] if isinstance(x, list) else x

        return fill(tree)

    def close(self, abort: bool = False) -> None:
        """Shut the pool down (``abort``: Ctrl-C or an error; never wait on busy workers)."""
        if self._pool is not None:
            from ..analysis.study.executors import POOL_STOP_S, stop_pool

            pool, self._pool = self._pool, None
            if abort:
                stop_pool(pool)  # the workers terminated (killed after POOL_STOP_S) ...
                manager = getattr(pool, "_executor_manager_thread", None)
                if manager is not None:  # ... then its manager thread sees them gone and releases the queues
                    manager.join(POOL_STOP_S)
            else:
                pool.shutdown(wait=True)


# ----------------------------------------------------------------------------- formatting
def idealised_sets(sc) -> list[str]:
    """Settings that turn the built-in or the deployable default into the idealised reference (the former default).

    The exact sgn(sigma) (true x3' of the simulated plant, which no sensor gives), no
    actuator limit, the common switching gain ``controller.gain`` for every controller, and
    the continuous observer (the scenario's default mode, the paper's Simulink block).
    """
    common = float(sc.sections.controller.value("controller.gain"))
    return [*CONTINUOUS_SETS, "controller.sign=exact", "plant.u_limit=0"] + [
        f"controller.{c}.gain={common!r}" for c in ("tsmc", "esosmc", "dobtsmc")
    ]


def _remark3_tau_ts_sets(sc) -> list[str]:
    """The idealised reference with the paper's literal Remark 3 (tau = Ts) instead of the exact sign."""
    sets = [s for s in idealised_sets(sc) if s != "controller.sign=exact"]
    return sets + ["controller.sign=remark3"] + [f"controller.{c}.sign_lag=1" for c in ("tsmc", "esosmc", "dobtsmc")]


def sign_text(spec) -> str:
    """The sign source of one controller spec in words."""
    if spec.sign == "remark3":
        return f"Remark 3 over tau = {spec.sign_lag} Ts"
    return {"exact": "exact sigma", "observer": "eq. (32) observer"}.get(spec.sign, spec.sign)


@dataclass
class Measured:
    """Every closed-loop statistic the claims and choices quote (one :func:`stats` dict per run).

    ``deployable`` is the built-in scenario in the deployed mode (:data:`DEPLOYED_SETS`, the
    verdicts' basis); ``continuous`` the built-in scenario as shipped (the paper's Simulink
    block); ``idealised`` the reference of :func:`idealised_sets`; the alternatives vary the
    deployable default.
    """

    scenario: Any  # the resolved deployable default (``eha`` + DEPLOYED_SETS)
    deployable: dict  # controller -> stats
    continuous: dict  # controller -> stats, the built-in scenario (continuous observer)
    idealised: dict  # controller -> stats, exact sign, no limit, common gain (continuous)
    no_limit: dict  # esosmc, dobtsmc: the default without the actuator limit
    printed_alpha: dict  # tsmc, dobtsmc with the printed alpha order
    esosmc_paper_c: dict  # ESOSMC with the paper's c
    remark3_tau_ts: dict  # esosmc, dobtsmc: idealised but Remark 3 with tau = Ts (the paper's)
    remark3_tau_ts_gain3000: dict
    noise_free: dict  # the noise readings: continuous mode (they explain the paper's Simulink figures) ...
    position_noise_only: dict
    pressure_noise_1000: dict
    noise_as_variance: dict
    noise_deployable: dict  # ... and in the deployed mode: no noise (esosmc, dobtsmc), 1000 Pa (dobtsmc)
    seeds: dict  # controller -> [stats per noise seed in SEEDS] (deployable)
    gain3000: dict
    gain_common: dict  # DOBTSMC at the common gain controller.gain
    T: dict  # T -> stats
    T10_gain3000: dict
    eso_b5: dict
    x0_equal_pressures: dict
    x0_low_pressures: dict
    variation_nominal: dict
    mc: dict  # DOBTSMC gain -> [stats per random parameter variation], deployable default otherwise
    mc_idealised: list  # idealised DOBTSMC over the same variations

    @property
    def window(self) -> list:
        return self.deployable["dobtsmc"]["window"]

    @property
    def wtxt(self) -> str:
        return f"{self.window[0]:g}-{self.window[1]:g} s"

    def spec(self, controller) -> ControllerSpec:
        return self.scenario.specs[controller]

    @property
    def gain(self) -> float:
        """DOBTSMC's switching gain in the default."""
        return float(self.spec("dobtsmc").gain)

    @property
    def common_gain(self) -> float:
        return float(self.scenario.sections.controller.value("controller.gain"))

    def spread(self, key) -> dict:
        """controller -> (min, max) of ``key`` over the noise seeds (deployable default)."""
        return {c: (min(s[key] for s in v), max(s[key] for s in v)) for c, v in self.seeds.items()}

    @property
    def mc_fail(self) -> dict:
        """gain -> random variations that diverge or leave +-FAIL_BAND (``"idealised"``: the reference)."""

        def fails(v):
            return sum(1 for s in v if s["diverged"] or s["x1_hw"] > FAIL_BAND)

        return {**{g: fails(v) for g, v in self.mc.items()}, "idealised": fails(self.mc_idealised)}

    def numbers(self) -> dict:
        """The statistics behind the text, as ``reproduce_eha`` returns them (SI units)."""
        skip = {"scenario", "seeds", "mc", "mc_idealised"}
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip}
        out.update(
            mc_fail=self.mc_fail,
            seed_spread_x1=self.spread("x1_hw"),
            seed_spread_err=self.spread("err_hw"),
        )
        return out


def _run_references(runs):
    """The continuous mode, the idealised reference, the paper's literal Remark 3 and the default without its
    actuator limit."""
    sc = runs.base
    r3 = _remark3_tau_ts_sets(sc)
    return {
        "continuous": {c: runs.run(c, CONTINUOUS_SETS) for c in ("tsmc", "esosmc", "dobtsmc")},
        "idealised": {c: runs.run(c, idealised_sets(sc), keep=f"{c}_idealised") for c in ("tsmc", "esosmc", "dobtsmc")},
        "remark3_tau_ts": {c: runs.run(c, r3) for c in ("esosmc", "dobtsmc")},
        "remark3_tau_ts_gain3000": runs.run("dobtsmc", r3 + ["controller.dobtsmc.gain=3000"]),
        "no_limit": {c: runs.run(c, ["plant.u_limit=0"]) for c in ("esosmc", "dobtsmc")},
    }


def _run_readings(runs):
    """The readings the paper leaves open: alpha order, ESOSMC's c."""
    alpha_printed = f"controller.alpha=[{', '.join(repr(a) for a in PRINTED_ALPHA)}]"
    paper_c = f"controller.esosmc.c=[{', '.join(repr(c) for c in PAPER_C)}]"
    return {
        "printed_alpha": {c: runs.run(c, [alpha_printed], keep=f"{c}_printed") for c in ("tsmc", "dobtsmc")},
        "esosmc_paper_c": runs.run("esosmc", [paper_c]),
    }


def _noise_readings(runs, mode_sets):
    """The noise readings (none, position only, 1000 Pa, as variances) in the mode ``mode_sets`` selects."""
    both, ms = ("esosmc", "dobtsmc"), list(mode_sets)
    return {
        "noise_free": {c: runs.run(c, ms + ["noise.level=[0.0, 0.0, 0.0, 0.0]"]) for c in both},
        "position_noise_only": {c: runs.run(c, ms + ["noise.level=[0.0005, 0.0, 0.0, 0.0]"]) for c in both},
        "pressure_noise_1000": runs.run("dobtsmc", ms + ["noise.level=[0.0005, 0.0, 1000.0, 1000.0]"]),
        "noise_as_variance": {c: runs.run(c, ms + ["noise.kind=variance"]) for c in both},
    }


def _run_noise(runs, default):
    """The noise readings (continuous mode, the paper's setting; the deployed DOB error's parts) and the noise seeds."""
    return {
        **_noise_readings(runs, CONTINUOUS_SETS),
        "noise_deployable": {  # what the deployed DOB's error is made of (the est_err notes)
            "noise_free": {c: runs.run(c, ["noise.level=[0.0, 0.0, 0.0, 0.0]"]) for c in ("esosmc", "dobtsmc")},
            "pressure_noise_1000": runs.run("dobtsmc", ["noise.level=[0.0005, 0.0, 1000.0, 1000.0]"]),
        },
        "seeds": {
            c: [default[c]] + [runs.run(c, [f"noise.seed={s}"]) for s in SEEDS[1:]] for c in ("esosmc", "dobtsmc")
        },
    }


def _run_settings(runs):
    """The settings the paper does not give: gain, T, ESO, initial state, variation."""
    common = float(runs.base.sections.controller.value("controller.gain"))
    return {
        "gain3000": runs.run("dobtsmc", ["controller.dobtsmc.gain=3000"]),
        "gain_common": runs.run("dobtsmc", [f"controller.dobtsmc.gain={common!r}"]),
        "T": {T: runs.run("dobtsmc", [f"controller.T={T}"]) for T in (0.1, 10.0)},
        "T10_gain3000": runs.run("dobtsmc", ["controller.T=10", "controller.dobtsmc.gain=3000"]),
        "eso_b5": runs.run("esosmc", ["observer.eso.b=5"]),
        "x0_equal_pressures": runs.run("dobtsmc", ["plant.x0=[0.05, 0.0, 3.0e6, 3.0e6]"]),
        "x0_low_pressures": runs.run("dobtsmc", ["plant.x0=[0.05, 0.0, 6.4e5, 1.0e6]"]),
        "variation_nominal": runs.run("dobtsmc", ["plant.variation=nominal"]),
    }


def _run_variations(runs, gains):
    """DOBTSMC over MC_SEEDS random parameter variations at each gain, and the idealised reference (band only:
    :func:`band_stats`).  The same plants in the continuous mode: ``benchmarks/sensor_table.py --plants 20``."""

    def over(sets):
        return [
            runs.run("dobtsmc", ["plant.variation=random", f"plant.variation_seed={s}"] + sets, light=True)
            for s in range(MC_SEEDS)
        ]

    return {
        "mc": {g: over([f"controller.dobtsmc.gain={g!r}"]) for g in gains},
        "mc_idealised": over(idealised_sets(runs.base)),
    }


def declare(runs, say) -> dict:
    """Every closed loop the claims and choices need (progress: four steps): the kept runs (the figures') now,
    the others queued on ``runs``; the tree of their stats and placeholders (:func:`measured` fills it)."""
    sc = runs.base
    gains = sorted({3000.0, float(sc.specs["dobtsmc"].gain), float(sc.sections.controller.value("controller.gain"))})
    say("EHA: deployable default (discrete observer), continuous mode and idealised reference (TSMC, ESOSMC, DOBTSMC)")
    default = {c: runs.run(c, keep=c) for c in ("tsmc", "esosmc", "dobtsmc")}
    references = _run_references(runs)
    say("EHA: printed alpha order, ESOSMC with the paper's c")
    readings = _run_readings(runs)
    say("EHA: noise readings, noise seeds, switching gain, T, ESO and initial-state alternatives")
    noise = _run_noise(runs, default)
    settings = _run_settings(runs)
    say(f"EHA: {MC_SEEDS} random parameter variations at DOBTSMC gain {', '.join(f'{g:g}' for g in gains)}")
    variations = _run_variations(runs, gains)
    return {"deployable": default, **references, **readings, **noise, **settings, **variations}


def measured(runs, tree: dict) -> Measured:
    """The :class:`Measured` of a :func:`declare` tree, once the queued runs are done (:meth:`Runs.resolve`)."""
    return Measured(scenario=runs.base, **runs.resolve(tree))


def measure(runs, say) -> Measured:
    """:func:`declare` and :func:`measured` in one (progress: four steps)."""
    return measured(runs, declare(runs, say))

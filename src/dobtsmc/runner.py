"""Run scenarios to result folders (what ``dobtsmc simulate`` does)."""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor

from .analysis.metrics import compute_metrics
from .controllers.spec import CONTROLLERS
from .errors import ConfigError
from .scenario import load_scenario
from .sim.engine import simulate


def run_controllers(scenario, controllers=None, *, threads=2):
    """Simulate several controllers of one scenario (threads: the compiled loop releases the GIL).

    Returns a dict ``{controller: SimulationResult}`` in the requested order.
    """
    names = list(controllers or scenario.controllers)
    for c in names:
        if c not in CONTROLLERS:
            raise ConfigError("--controller", c, f"must be one of {', '.join(CONTROLLERS)}")
    if len(names) > 1 and threads > 1:
        simulate(scenario, names[0])  # compile/load once before fanning out
        with ThreadPoolExecutor(min(threads, len(names))) as ex:
            results = list(ex.map(lambda c: simulate(scenario, c), names))
    else:
        results = [simulate(scenario, c) for c in names]
    return dict(zip(names, results))


class OutputFolder:
    """Write into a hidden temporary folder; move into place only on success.

    Nothing half-written is left behind if anything fails.
    """

    def __init__(self, out):
        self.out = os.path.abspath(out)
        parent = os.path.dirname(self.out)
        os.makedirs(parent, exist_ok=True)
        self.tmp = tempfile.mkdtemp(prefix=".dobtsmc-", dir=parent)

    def path(self, name):
        return os.path.join(self.tmp, name)

    def commit(self):
        os.makedirs(self.out, exist_ok=True)
        for name in os.listdir(self.tmp):
            dst = os.path.join(self.out, name)
            if os.path.isdir(dst) and not os.path.islink(dst):
                shutil.rmtree(dst)
            os.replace(os.path.join(self.tmp, name), dst)
        os.rmdir(self.tmp)

    def discard(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, et, ev, tb):
        if et is None:
            self.commit()
        else:
            self.discard()
        return False


def write_results(results, scenario, folder, *, fmt="csv", plots=True):
    """Time series, ``metrics.json``, ``scenario.toml`` and plots into ``folder`` (an OutputFolder)."""
    metrics = {name: compute_metrics(res) for name, res in results.items()}

    def write_series(item):
        name, res = item
        if fmt == "netcdf":
            res.to_netcdf(folder.path(f"{name}.nc"))
        else:
            res.to_csv(folder.path(f"{name}.csv"))

    with ThreadPoolExecutor(2) as ex:  # pyarrow writes without the GIL while we plot
        futs = [ex.submit(write_series, item) for item in results.items()]
        with open(folder.path("metrics.json"), "w") as fh:
            json.dump(metrics, fh, indent=2)
        with open(folder.path("scenario.toml"), "w") as fh:
            fh.write(scenario.to_toml())
        if plots:
            from .report.plots import comparison_plots

            comparison_plots(results, folder.tmp)
        for f in futs:
            f.result()
    return metrics


def simulate_to_folder(source, *, controllers=None, sets=(), out="results", fmt="csv", plots=True, log=None):
    """Load a scenario, simulate, and write everything to ``out``.

    Parameters
    ----------
    source : str or path
        Built-in scenario name or TOML file.
    controllers : list of str, optional
        Default: the scenario's ``controller.run``.
    sets : list of "KEY=VALUE"
    out : path
        Output folder (created; existing files of the same name are replaced).
    fmt : {"csv", "netcdf"}
    plots : bool

    Returns
    -------
    dict
        The metrics, ``{controller: {...}}``.
    """
    scenario = load_scenario(source, sets)
    if plots:  # import matplotlib while the compiled loops (which release the GIL) run
        import threading

        from .report.plots import _plt
        pre = threading.Thread(target=_plt, daemon=True)
        pre.start()
    results = run_controllers(scenario, controllers)
    with OutputFolder(out) as folder:
        metrics = write_results(results, scenario, folder, fmt=fmt, plots=plots)
    if log:
        for name, m in metrics.items():
            log(f"{name:8s} settle {m['settle_time_s']:.4g} s  x1 in [{m['x1_band'][0]:.3g}, {m['x1_band'][1]:.3g}]"
                f"  u_tv {m['u_tv_per_s']:.3g}/s")
        log(f"wrote {os.path.abspath(out)}")
    return metrics

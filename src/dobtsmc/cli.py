"""Command line: a thin layer over the library.  Bad input -> one message, exit code 2.

Every ``--out`` follows the one rule of :mod:`dobtsmc.outdir` (checked by the library call)."""

from __future__ import annotations

import argparse
import os
import sys

from .errors import ConfigError, SimulationDiverged, SimulationSingular

__all__ = [
    "KINDS",
    "WHERE",
    "builtins",
    "build_parser",
    "main",
    "REDELIVER_S",
    "entry",
    "COMMANDS",
    "QUIET_RESOURCE_TRACKER",
]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        print(f"dobtsmc: error: {message}", file=sys.stderr)
        sys.exit(2)


class _Unset(argparse.Action):
    """``--unset KEY``: appends ``(KEY, UNSET)`` to the ``--set`` list, so sets and unsets apply in the order given."""

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: ANN204 (argparse's protocol)
        from .scenario.merge import UNSET

        items = list(getattr(namespace, self.dest, None) or [])
        items.append((values.strip(), UNSET))
        setattr(namespace, self.dest, items)


def _add_set_flags(p, help_set: "str | None" = "override a dotted key") -> None:
    """``--set KEY=VALUE`` and ``--unset KEY`` (one list, in the order given; docs/scenarios.md)."""
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help=help_set)
    p.add_argument(
        "--unset",
        action=_Unset,
        dest="set",
        metavar="KEY",
        help="remove a dotted key (its default, or left out; e.g. reference.steps)",
    )


def _studies_epilog():
    try:  # the listing of analysis.study.builtin_studies without importing that module (startup time)
        from importlib import resources

        names = ", ".join(
            sorted(p.name[:-5] for p in resources.files("dobtsmc.studies").iterdir() if p.name.endswith(".toml"))
        )
    except Exception:  # pragma: no cover - help must never fail
        names = "?"
    return f"built-in studies: {names} (dobtsmc sweep --list; print one with dobtsmc sweep --show NAME)"


KINDS = (  # what `dobtsmc list` prints: (heading, package of the TOML files, how to use one)
    ("scenarios", "dobtsmc.scenarios", "dobtsmc simulate NAME --out DIR; dobtsmc show NAME prints one"),
    ("tuning recipes", "dobtsmc.tunes", "dobtsmc tune NAME --out DIR; dobtsmc tune --init SCENARIO starts one"),
    ("studies", "dobtsmc.studies", "dobtsmc sweep NAME --out DIR; dobtsmc sweep --show NAME prints one"),
)
WHERE = (
    "Built-in scenarios, tuning recipes and studies: `dobtsmc list` prints every one with its description "
    "(the TOML files in the installed package's scenarios/, tunes/ and studies/ folders). A command takes a "
    "built-in name or a TOML file of your own."
)


def builtins() -> list:
    """``[(heading, usage, [(name, description), ...]), ...]`` of :data:`KINDS`: every TOML file the package ships,
    its ``description`` (read here, without importing the package's modules: help stays fast)."""
    import tomllib
    from importlib import resources

    out = []
    for heading, package, usage in KINDS:
        items = []
        for path in sorted(resources.files(package).iterdir(), key=lambda q: q.name.removesuffix(".toml")):
            if path.name.endswith(".toml"):
                try:
                    desc = str(tomllib.loads(path.read_text(encoding="utf-8")).get("description", ""))
                except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError) as exc:  # never for the package's own
                    desc = f"(unreadable: {exc})"
                items.append((path.name[:-5], desc))
        out.append((heading, usage, items))
    return out


def build_parser() -> argparse.ArgumentParser:
    """The ``dobtsmc`` parser: one sub-parser per command (:data:`COMMANDS`)."""
    from ._version import __version__

    p = _Parser(
        prog="dobtsmc", description="Disturbance-observer-based terminal sliding mode control toolkit", epilog=WHERE
    )
    p.add_argument("--version", action="version", version=f"dobtsmc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    adders = (_add_simulate, _add_show, _add_reproduce, _add_sweep, _add_export, _add_check, _add_design)
    for add in (*adders, _add_tune, _add_list):
        add(sub)
    return p


def _add_list(sub) -> None:
    sub.add_parser(
        "list",
        help="print every built-in scenario, tuning recipe and study with its description",
        description=WHERE,
    )


def _list(args) -> int:
    for heading, usage, items in builtins():
        print(f"{heading} ({usage}):")
        w = max((len(n) for n, _ in items), default=0)
        for name, desc in items:
            print(f"  {name:{w}s}  {desc}")
        print()
    return 0


def _add_simulate(sub) -> None:
    s = sub.add_parser("simulate", help="simulate controllers on a scenario")
    s.add_argument("scenario", help="built-in name (dobtsmc list) or a TOML file")
    s.add_argument(
        "--controller",
        action="append",
        metavar="NAME",
        help="tsmc, esosmc, dobtsmc or pid (repeatable; default: the scenario's controller.run)",
    )
    _add_set_flags(s)
    s.add_argument("--out", default="results", metavar="DIR", help="output folder, new or empty (default: results)")
    s.add_argument(
        "--overwrite",
        action="store_true",
        help="replace DIR if it holds a previous simulate result and nothing else (see dobtsmc.outdir)",
    )
    s.add_argument(
        "--format",
        choices=("parquet", "csv", "netcdf", "none"),
        default="parquet",
        help="time-series format (default: parquet; none: metrics and plots only)",
    )
    s.add_argument("--no-plots", action="store_true", help="skip the comparison plots")
    _add_report_flag(s)
    s.add_argument(
        "--report-full-rate",
        action="store_true",
        help="report.html with every sample (no envelope; large files) instead of the 5 MB budget",
    )


def _add_report_flag(p) -> None:
    p.add_argument("--no-report", action="store_true", help="skip report.html (the interactive HTML report)")


def _add_show(sub) -> None:
    sh = sub.add_parser("show", help="print the full resolved scenario as TOML")
    sh.add_argument("scenario", help="built-in name (dobtsmc list) or a TOML file")
    _add_set_flags(sh, None)


def _add_reproduce(sub) -> None:
    r = sub.add_parser("reproduce", help="reproduce the paper's figures and claims")
    r.add_argument("study", choices=("numerical", "eha", "all"))
    r.add_argument("--out", default="reproduction", metavar="DIR")
    r.add_argument(
        "--overwrite", action="store_true", help="replace DIR if it holds a previous reproduction and nothing else"
    )
    r.add_argument("--quick", action="store_true", help="skip the slow extra studies (fig6 sweep)")
    r.add_argument(
        "--scenario",
        default="eha",
        metavar="FILE",
        help="the EHA section's scenario: the built-in eha (default) or a file building on it, e.g. "
        "docs/examples/eha_physical.toml (the EHA written as physics)",
    )
    _add_report_flag(r)


def _add_sweep(sub) -> None:
    w = sub.add_parser("sweep", help="run a study (grid / Monte Carlo) over a scenario", epilog=_studies_epilog())
    w.add_argument("study", nargs="?", help="built-in study name (see --list) or a study TOML file")
    w.add_argument("--list", action="store_true", help="list the built-in studies and exit")
    w.add_argument("--show", action="store_true", help="print the study's TOML and exit")
    w.add_argument("--out", default=None, metavar="DIR", help="output folder, new or empty (required to run)")
    w.add_argument("--workers", type=int, default=None, metavar="N", help="local processes (default: all cores)")
    w.add_argument(
        "--dask",
        default=None,
        metavar="local|ADDRESS",
        help="run on a Dask LocalCluster ('local') or a scheduler at tcp://host:port",
    )
    w.add_argument("--resume", action="store_true", help="continue a sweep in DIR (only a folder sweep started)")
    w.add_argument("--no-progress", action="store_true")
    _add_report_flag(w)


def _add_export(sub) -> None:
    x = sub.add_parser("export", help="export a controller as C99 (and an FMU) with golden vectors")
    x.add_argument("scenario", help="built-in name (dobtsmc list) or a TOML file")
    x.add_argument(
        "--controller", default="dobtsmc", metavar="NAME", help="tsmc, esosmc, dobtsmc or pid (default dobtsmc)"
    )
    x.add_argument("--out", required=True, metavar="DIR", help="output folder (new or empty)")
    _add_set_flags(x)
    x.add_argument("--prefix", default="dobtsmc", metavar="P", help="C prefix of every name (default dobtsmc)")
    x.add_argument("--precision", choices=("double", "single"), default="double")
    x.add_argument("--fmu", action="store_true", help="also build an FMI 2.0 co-simulation FMU")
    x.add_argument(
        "--fmu-feedthrough",
        action="store_true",
        help="the FMU's u at a communication point from the inputs at that point (default: from the previous point's)",
    )
    x.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help="golden-vector samples, at most the run's (default 20000, or the whole run if shorter)",
    )
    x.add_argument(
        "--overwrite", action="store_true", help="replace DIR if it holds a previous export and nothing else"
    )


def _add_check(sub) -> None:
    k = sub.add_parser("check", help="check a design against the paper's conditions (exit 1 if one fails)")
    k.add_argument("scenario", help="built-in name (dobtsmc list) or a TOML file")
    k.add_argument(
        "--controller", default="dobtsmc", metavar="NAME", help="tsmc, esosmc, dobtsmc or pid (default dobtsmc)"
    )
    k.add_argument("--json", action="store_true", help="machine-readable output")
    _add_set_flags(k)


def _add_design(sub) -> None:
    d = sub.add_parser(
        "design", help="propose a design for a plant and verify it by runs (writes DIR/design.toml, DIR/design.md)"
    )
    d.add_argument("scenario", help="a TOML file of a user or physical plant (or a built-in name)")
    d.add_argument("--out", required=True, metavar="DIR", help="output folder, new or empty")
    d.add_argument("--quiet", action="store_true", help="no progress lines")
    _add_set_flags(d)


def _add_tune(sub) -> None:
    t = sub.add_parser("tune", help="tune a design for robustness over a study (Optuna)")
    t.add_argument("recipe", nargs="?", help="built-in recipe name (dobtsmc list) or a TOML file")
    t.add_argument("--out", metavar="DIR", help="output folder, new or empty (SQLite storage, best.toml, report.md)")
    t.add_argument("--trials", type=int, default=None, metavar="N", help="total trials (default: the recipe's)")
    v_help = "samples per grid value of the recipe's validation of base and best (default: the recipe's; 0: none)"
    t.add_argument("--validate", type=int, default=None, metavar="N", help=v_help)
    t.add_argument("--workers", type=int, default=None, metavar="N", help="local processes per trial's runs")
    t.add_argument("--dask", default=None, metavar="local|ADDRESS", help="run the trials' runs on Dask")
    t.add_argument("--resume", action="store_true", help="continue a tuning in DIR (only a folder tune started)")
    t.add_argument("--seed", type=int, default=None, metavar="S", help="sampler seed (default: the recipe's)")
    t.add_argument("--init", default=None, metavar="SCENARIO", help="write a starting recipe for SCENARIO to stdout")
    t.add_argument("--no-progress", action="store_true")
    _add_report_flag(t)


def main(argv=None) -> int:
    """Run one command; the exit code: 0 done, 1 a check failed, 2 bad input, 3 a run diverged, 4 a run lost
    tracking, 5 a run reached a singular chain form (:mod:`dobtsmc.status`: the worst run's), 130 Ctrl-C."""
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:
        print("dobtsmc: interrupted", file=sys.stderr)
        return 130
    try:
        return COMMANDS[args.command](args)
    except ConfigError as exc:
        print(f"dobtsmc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. a disk that fills up while a sweep writes: one line, no traceback
        print(f"dobtsmc: error: {_os_error(exc, getattr(args, 'out', None))}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:  # (a singular one is a kind of it: exit code 5) a command that stops at one
        print(f"dobtsmc: {exc}", file=sys.stderr)
        return 5 if isinstance(exc, SimulationSingular) else 3
    except KeyboardInterrupt as exc:  # printed once: the library only raises (with a message if it has one)
        print(f"dobtsmc: {exc.args[0] if exc.args else 'interrupted'}", file=sys.stderr)
        return 143 if _TERMINATED else 130
    except MemoryError:  # an allocation the memory check could not foresee (scenario.check_memory)
        print(
            "dobtsmc: error: out of memory: make the run smaller (a larger sim.record_every, "
            "a shorter sim.t_end, fewer --workers)",
            file=sys.stderr,
        )
        return 2


def _simulate(args) -> int:
    from .runner import simulate_to_folder
    from .status import exit_code

    metrics = simulate_to_folder(
        args.scenario,
        controllers=args.controller,
        sets=args.set,
        out=args.out,
        fmt=args.format,
        plots=not args.no_plots,
        overwrite=args.overwrite,
        log=lambda msg: print(msg, flush=True),
        report=False if args.no_report else "full" if args.report_full_rate else True,
    )
    for name, m in metrics.items():  # every run that is not ok: one line on stderr (its record is written)
        if m["status"] != "ok":
            print(f"dobtsmc: {name}: {m['status']}: {m.get('status_reason', '')}", file=sys.stderr)
    return exit_code(m["status"] for m in metrics.values())  # 0 all ok, else the worst run's (dobtsmc.status)


def _show(args) -> int:
    import tomli_w

    from .runner import portable_data
    from .scenario import load_scenario

    # plant.file relative to the current folder (where the printed scenario is saved), own description;
    # the plant's parameters (nominal and simulated values, units) first, as TOML comments
    sc = load_scenario(args.scenario, args.set)
    data = portable_data(sc.data, os.getcwd(), diff=False)
    chain = ""
    if sc.plant.derived:  # a physical plant file: its derived chain form, to check against one's own derivation
        from .plants.physical.model import chain_text

        chain = chain_text(sc.plant) + "\n"
    sys.stdout.write(sc.parameter_table() + "\n" + chain + tomli_w.dumps(data))
    return 0


def _reproduce(args) -> int:
    from .report.reproduce import Progress, reproduce, summary_line

    claims = reproduce(
        args.study,
        args.out,
        quick=args.quick,
        overwrite=args.overwrite,
        progress=Progress(),
        report=not args.no_report,
        eha_scenario=args.scenario,
    )
    print(summary_line(claims, args.out))
    return 0


def _export(args) -> int:
    from .export import export_controller
    from .export.fmu import FmuBuildError
    from .export.names import signals
    from .scenario import load_scenario

    try:
        sc = load_scenario(args.scenario, args.set)
        written = export_controller(
            sc,
            args.controller,
            args.out,
            prefix=args.prefix,
            precision=args.precision,
            fmu=args.fmu,
            samples=args.samples,
            overwrite=args.overwrite,
            feedthrough=args.fmu_feedthrough,
        )
    except FmuBuildError as exc:  # a missing tool, not bad input: nothing was written
        print(f"dobtsmc: error: --fmu: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {', '.join(written)} to {os.path.abspath(args.out)}")
    sig = signals(sc, args.controller)
    shown = lambda xs: ", ".join(x.name if x.unit == "1" else f"{x.name} ({x.unit})" for x in xs)  # noqa: E731
    ref = f", ref = [{shown(sig.ref)}] at t_k" if sig.ref else ""
    call = f"{args.prefix}_step(s, y{', ref' if sig.ref else ''})"
    print(f"{call} takes y = [{shown(sig.y)}] measured at t_k{ref}; returns {shown([sig.u])}")
    return 0


def _check(args) -> int:
    """``dobtsmc check SCENARIO [--controller NAME] [--json] [--set K=V ...]``: 0 pass, 1 a check fails."""
    import json

    from .analysis.check import check_design, format_table

    rep = check_design(args.scenario, args.set, args.controller)
    sys.stdout.write(json.dumps(rep.to_dict(), indent=2) + "\n" if args.json else format_table(rep))
    return 0 if rep.ok else 1


def _design(args) -> int:
    """``dobtsmc design SCENARIO --out DIR [--set K=V ...]``: 0 every verification run is ok and sliding, else the
    worst run's status code (:meth:`~dobtsmc.analysis.design.DesignResult.exit_code`)."""
    from .analysis.design import design_scenario

    res = design_scenario(args.scenario, args.set, args.out, log=None if args.quiet else lambda m: print(m, flush=True))
    print(res.summary())
    for line in res.problems():
        print(line, file=sys.stderr)
    return res.exit_code()


def _tune(args) -> int:
    """``dobtsmc tune RECIPE --out DIR [--trials N] [--validate N] [--workers N | --dask ADDRESS] [--resume] [--seed S]``;
    ``dobtsmc tune --init SCENARIO`` prints a starting recipe."""
    if args.init is not None:
        from .analysis.tune import init_recipe

        sys.stdout.write(init_recipe(args.init))
        return 0
    if args.recipe is None:
        raise ConfigError("recipe", None, "is required (a built-in recipe name or a TOML file), or use --init SCENARIO")
    if args.out is None:
        raise ConfigError("--out", None, "is required: the tuning folder")
    if args.workers is not None and args.dask is not None and args.dask != "local":
        raise ConfigError("--workers", args.workers, "applies to the local pool and --dask local only")
    from .analysis.tune import run_tune

    res = run_tune(
        args.recipe,
        args.out,
        trials=args.trials,
        workers=args.workers,
        dask=args.dask,
        resume=args.resume,
        seed=args.seed,
        progress=None if args.no_progress else (lambda msg: print(msg, file=sys.stderr, flush=True)),
        report=not args.no_report,
        validate=args.validate,
    )
    with open(os.path.join(res.out, "report.md"), encoding="utf-8") as fh:
        sys.stdout.write(fh.read())
    print(f"\nwrote {res.out}")
    return 0


def _warning_lines():
    """``--no-progress``: no bar, but the sweep's warnings (a report not written, rows dropped) as lines on
    stderr, as the bar's are, not as Python warnings."""
    from .analysis.study import SweepProgress

    class Warnings(SweepProgress):
        def warn(self, message: str) -> None:
            print(f"dobtsmc: warning: {message}", file=sys.stderr)

    return Warnings()


def _sweep(args) -> int:
    """``dobtsmc sweep STUDY --out DIR [--workers N] [--dask local|ADDRESS] [--resume]``.

    Prints the summary (Markdown) on stdout; returns the exit code (0 when every run was
    attempted, even if some are recorded as failed).
    """
    from .analysis.study import TqdmProgress, builtin_studies, read_study_data, run_study, summary_markdown

    if args.list:
        for name in builtin_studies():
            raw, _ = read_study_data(name)
            print(f"{name:18s} {raw.get('description', '')}")
        return 0
    if args.study is None:
        raise ConfigError(
            "study", None, f"is required: a built-in study ({', '.join(builtin_studies())}) or a study TOML file"
        )
    if args.show:
        read_study_data(args.study)  # checks it exists and parses
        if args.study in builtin_studies() and not os.path.isfile(args.study):
            from importlib import resources

            sys.stdout.write((resources.files("dobtsmc.studies") / f"{args.study}.toml").read_text())
        else:
            with open(args.study, encoding="utf-8") as fh:
                sys.stdout.write(fh.read())
        return 0
    if args.out is None:
        raise ConfigError("--out", None, "is required to run a sweep: the folder for its results")
    res = run_study(
        args.study,
        args.out,
        workers=args.workers,
        dask=args.dask,
        resume=args.resume,
        progress=_warning_lines() if args.no_progress else TqdmProgress(sys.stderr),
        report=not args.no_report,
    )
    sys.stdout.write(summary_markdown(res.summary, res.study))
    msg = (
        f"\n{res.n_runs} runs x {len(res.study.controllers)} controllers "
        f"({res.n_ran} computed now, {res.n_runs - res.n_ran} resumed) in {res.elapsed_s:.1f} s"
    )
    if res.n_failed:
        ended = ", ".join(f"{n} {s}" for s, n in (res.statuses or {}).items() if n and s != "ok")
        msg += f"; {res.n_failed} rows not ok: {ended} (status/reason in results.parquet)"
    print(msg + f"\nwrote {res.out}")
    return 0


def _os_error(exc: OSError, out) -> str:
    """One line for an OS error that reached the command: the output folder it was writing (``--out``) named
    when there is one, the file when the error names one outside it, and the system's reason."""
    reason = exc.strerror or str(exc)
    where = f" ({exc.filename})" if exc.filename and not (out and str(exc.filename).startswith(str(out))) else ""
    if out:
        return f"--out = {str(out)!r}: could not be written ({reason}){where}"
    return f"{reason}{where}"


_TERMINATED: list = []  # a SIGTERM arrived (main's exit code is then 143)


def _terminate(signum, frame):
    """SIGTERM as a Ctrl-C: the same cleanup (pools stopped, temporaries removed, nothing half-written)
    and one line, instead of a death that leaves the pool's semaphores to the resource tracker's warning."""
    _TERMINATED.append(signum)
    raise KeyboardInterrupt("terminated")


REDELIVER_S = 0.05  # a swallowed interrupt is sent again this much later


def _unraisable(unraisable) -> None:
    """``sys.unraisablehook``: a Ctrl-C (or SIGTERM) that landed where Python cannot raise (a ctypes callback
    of llvmlite while numba compiles, a weakref callback, a ``__del__``) was printed as "Exception ignored"
    and lost, and the command ran on; now the same signal is sent again once that code has returned.
    Anything else goes to the hook as before."""
    if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
        import signal
        import threading

        t = threading.Timer(REDELIVER_S, os.kill, (os.getpid(), signal.SIGTERM if _TERMINATED else signal.SIGINT))
        t.daemon = True
        t.start()
        return
    _PREVIOUS_HOOK(unraisable)


_PREVIOUS_HOOK = sys.unraisablehook

# A Ctrl-C while a pool starts or stops can leave a semaphore that the parent had unlinked but whose
# unregistering never reached multiprocessing's resource tracker; at exit the tracker then prints "leaked
# semaphore objects" and "No such file or directory" warnings (2-4 lines after the one line of the
# interrupt; about 1 in 1000 interrupted sweeps).  The tracker cleans up anyway: its warnings are
# stdlib noise, so the command line (not the library) silences that one module's UserWarnings.  The
# resource tracker, the fork server and the workers take their -W options from sys.warnoptions when
# they are started (subprocess._args_from_interpreter_flags).
QUIET_RESOURCE_TRACKER = "ignore::UserWarning:multiprocessing.resource_tracker"


def entry() -> None:
    """Console-script entry point.

    Results are written and closed before ``main`` returns; skipping the interpreter's
    teardown (numba/LLVM and thread-pool destructors, about 0.6 s) keeps short commands short.
    """
    import signal

    # one OpenBLAS thread unless the user chose otherwise: nothing a command runs needs threaded BLAS (the
    # matrices are the Kalman design's, n + 2 rows), and its thread pool costs 0.07 s of CPU at numpy's import
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:  # a parent that chose otherwise keeps its choice
        signal.signal(signal.SIGTERM, _terminate)
    sys.unraisablehook = _unraisable
    sys.warnoptions.append(QUIET_RESOURCE_TRACKER)
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


COMMANDS = {
    "simulate": _simulate,
    "show": _show,
    "reproduce": _reproduce,
    "sweep": _sweep,
    "export": _export,
    "check": _check,
    "design": _design,
    "tune": _tune,
    "list": _list,
}

if __name__ == "__main__":
    entry()

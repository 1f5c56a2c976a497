"""Command line: a thin layer over the library.  Bad input -> one message, exit code 2."""

from __future__ import annotations

import argparse
import os
import sys

from .errors import ConfigError, SimulationDiverged


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        print(f"dobtsmc: error: {message}", file=sys.stderr)
        sys.exit(2)


def _studies_epilog():
    try:  # the listing of analysis.study.builtin_studies without importing that module (startup time)
        from importlib import resources

        names = ", ".join(
            sorted(p.name[:-5] for p in resources.files("dobtsmc.studies").iterdir() if p.name.endswith(".toml"))
        )
    except Exception:  # pragma: no cover - help must never fail
        names = "?"
    return f"built-in studies: {names} (dobtsmc sweep --list; print one with dobtsmc sweep --show NAME)"


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _Parser(prog="dobtsmc", description="Disturbance-observer-based terminal sliding mode control toolkit")
    p.add_argument("--version", action="version", version=f"dobtsmc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("simulate", help="simulate controllers on a scenario")
    s.add_argument("scenario", help="built-in name (numerical, eha) or a TOML file")
    s.add_argument(
        "--controller",
        action="append",
        metavar="NAME",
        help="tsmc, esosmc or dobtsmc (repeatable; default: the scenario's controller.run)",
    )
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a dotted key")
    s.add_argument("--out", default="results", metavar="DIR", help="output folder, new or empty (default: results)")
    s.add_argument(
        "--overwrite",
        action="store_true",
        help="replace DIR if it holds a previous result (only what dobtsmc wrote there)",
    )
    s.add_argument(
        "--format",
        choices=("parquet", "csv", "netcdf", "none"),
        default="parquet",
        help="time-series format (default: parquet; none: metrics and plots only)",
    )
    s.add_argument("--no-plots", action="store_true", help="skip the comparison plots")

    sh = sub.add_parser("show", help="print the full resolved scenario as TOML")
    sh.add_argument("scenario")
    sh.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")

    r = sub.add_parser("reproduce", help="reproduce the paper's figures and claims")
    r.add_argument("study", choices=("numerical", "eha", "all"))
    r.add_argument("--out", default="reproduction", metavar="DIR")
    r.add_argument("--overwrite", action="store_true", help="replace DIR if it holds a previous reproduction")
    r.add_argument("--quick", action="store_true", help="skip the slow extra studies (fig6 sweep)")

    w = sub.add_parser("sweep", help="run a study (grid / Monte Carlo) over a scenario", epilog=_studies_epilog())
    w.add_argument("study", nargs="?", help="built-in study name (see --list) or a study TOML file")
    w.add_argument("--list", action="store_true", help="list the built-in studies and exit")
    w.add_argument("--show", action="store_true", help="print the study's TOML and exit")
    w.add_argument("--out", default=None, metavar="DIR", help="output folder (required to run)")
    w.add_argument("--workers", type=int, default=None, metavar="N", help="local processes (default: all cores)")
    w.add_argument(
        "--dask",
        default=None,
        metavar="local|ADDRESS",
        help="run on a Dask LocalCluster ('local') or a scheduler at tcp://host:port",
    )
    w.add_argument("--resume", action="store_true", help="continue an interrupted sweep in DIR")
    w.add_argument("--no-progress", action="store_true")
    x = sub.add_parser("export", help="export a controller as C99 (and an FMU) with golden vectors")
    x.add_argument("scenario", help="built-in name (numerical, eha) or a TOML file")
    x.add_argument("--controller", default="dobtsmc", metavar="NAME", help="tsmc, esosmc or dobtsmc (default dobtsmc)")
    x.add_argument("--out", required=True, metavar="DIR", help="output folder (new or empty)")
    x.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a dotted key")
    x.add_argument("--prefix", default="dobtsmc", metavar="P", help="C prefix of every name (default dobtsmc)")
    x.add_argument("--precision", choices=("double", "single"), default="double")
    x.add_argument("--fmu", action="store_true", help="also build an FMI 2.0 co-simulation FMU")
    x.add_argument("--samples", type=int, default=20_000, metavar="N", help="golden-vector samples (default 20000)")
    x.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")

    k = sub.add_parser("check", help="check a design against the paper's conditions (exit 1 if one fails)")
    k.add_argument("scenario", help="built-in name (numerical, eha) or a TOML file")
    k.add_argument("--controller", default="dobtsmc", metavar="NAME", help="tsmc, esosmc or dobtsmc (default dobtsmc)")
    k.add_argument("--json", action="store_true", help="machine-readable output")
    k.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a dotted key")

    t = sub.add_parser("tune", help="tune a design for robustness over a study (Optuna)")
    t.add_argument("recipe", nargs="?", help="built-in recipe name (eha-robust, numerical-noise) or a TOML file")
    t.add_argument("--out", metavar="DIR", help="output folder (SQLite storage, best.toml, report.md)")
    t.add_argument("--trials", type=int, default=None, metavar="N", help="total trials (default: the recipe's)")
    t.add_argument("--workers", type=int, default=None, metavar="N", help="local processes per trial's runs")
    t.add_argument("--dask", default=None, metavar="local|ADDRESS", help="run the trials' runs on Dask")
    t.add_argument("--resume", action="store_true", help="continue a tuning in DIR")
    t.add_argument("--seed", type=int, default=None, metavar="S", help="sampler seed (default: the recipe's)")
    t.add_argument("--init", default=None, metavar="SCENARIO", help="write a starting recipe for SCENARIO to stdout")
    t.add_argument("--no-progress", action="store_true")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "simulate":
            from .runner import simulate_to_folder

            simulate_to_folder(
                args.scenario,
                controllers=args.controller,
                sets=args.set,
                out=args.out,
                fmt=args.format,
                plots=not args.no_plots,
                overwrite=args.overwrite,
                log=lambda msg: print(msg, flush=True),
            )
        elif args.command == "show":
            from .scenario import load_scenario

            sys.stdout.write(load_scenario(args.scenario, args.set).to_toml())
        elif args.command == "reproduce":
            from .report.reproduce import Progress, reproduce, summary_line

            claims = reproduce(args.study, args.out, quick=args.quick, overwrite=args.overwrite, progress=Progress())
            print(summary_line(claims, args.out))
        elif args.command == "export":
            from .export import export_controller
            from .scenario import load_scenario

            if args.samples < 2:
                raise ConfigError("--samples", args.samples, "must be an integer >= 2")
            from .export.fmu import FmuBuildError

            try:
                written = export_controller(
                    load_scenario(args.scenario, args.set),
                    args.controller,
                    args.out,
                    prefix=args.prefix,
                    precision=args.precision,
                    fmu=args.fmu,
                    samples=args.samples,
                    overwrite=args.overwrite,
                )
            except FmuBuildError as exc:  # a missing tool, not bad input: nothing was written
                print(f"dobtsmc: error: --fmu: {exc}", file=sys.stderr)
                return 2
            print(f"wrote {', '.join(written)} to {os.path.abspath(args.out)}")
        elif args.command == "sweep":
            return _sweep(args)
        elif args.command == "check":
            from .analysis.check import cli_check

            return cli_check(args)
        elif args.command == "tune":
            from .analysis.tune import cli_tune

            return cli_tune(args)
    except ConfigError as exc:
        print(f"dobtsmc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. a disk that fills up while a sweep writes: one line, no traceback
        print(f"dobtsmc: error: {exc.strerror or exc}" + (f": {exc.filename}" if exc.filename else ""), file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"dobtsmc: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt as exc:  # printed once: the library only raises (with a message if it has one)
        print(f"dobtsmc: {exc.args[0] if exc.args else 'interrupted'}", file=sys.stderr)
        return 130
    return 0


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
        progress=False if args.no_progress else TqdmProgress(sys.stderr),
    )
    sys.stdout.write(summary_markdown(res.summary, res.study))
    msg = (
        f"\n{res.n_runs} runs x {len(res.study.controllers)} controllers "
        f"({res.n_ran} computed now, {res.n_runs - res.n_ran} resumed) in {res.elapsed_s:.1f} s"
    )
    if res.n_failed:
        msg += f"; {res.n_failed} rows failed (status/reason in results.parquet)"
    print(msg + f"\nwrote {res.out}")
    return 0


def entry() -> None:
    """Console-script entry point.

    Results are written and closed before ``main`` returns; skipping the interpreter's
    teardown (numba/LLVM and thread-pool destructors, about 0.6 s) keeps short commands short.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()

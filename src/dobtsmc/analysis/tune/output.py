"""Outputs of a tuning: trials.parquet, best.toml, history / importance plots, report.md."""

from __future__ import annotations

import json
import math
import os

from typing import TYPE_CHECKING

import numpy as np
import tomli_w

from ..._io import atomic_write, atomic_write_text
from ...scenario import load_scenario, read_sections, relative_files
from ...status import STATUSES
from .score import score, selected, statistic
from .recipe import Term, budget_warning, get_key

STATUS_NAMES = tuple(st.name for st in STATUSES)

__all__ = [
    "TIMING_COLUMNS",
    "trial_rows",
    "write_trials",
    "best_scenario_text",
    "plot_history",
    "importances",
    "plot_importance",
    "SUMMARY",
    "band_threshold",
    "term_units",
    "write_outputs",
    "report_markdown",
    "BOUND_NEAR",
    "near_bound",
    "STATUS_NAMES",
]

if TYPE_CHECKING:  # imported lazily at run time
    import pyarrow

TIMING_COLUMNS = ("eval_s", "busy_s", "duration_s")  # differ from run to run; everything else is deterministic


def trial_rows(recipe, study) -> list:
    """One dict per trial: number, state, value, parameters, term / constraint statistics, timing."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = {"number": t.number, "state": t.state.name, "value": t.value}
        for e in recipe.space:
            row[e.label] = t.params.get(e.label)
        ua = dict(t.user_attrs.get("score") or {}, recovered_from=t.user_attrs.get("recovered_from"))
        row["feasible"] = ua.get("feasible")
        row["n_failed"] = ua.get("n_failed")
        for name in STATUS_NAMES:  # the runs of the trial by status (dobtsmc.status): a column each
            row[f"runs {name}"] = (ua.get("statuses") or {}).get(name, 0) if ua.get("n_runs") else None
        for k, v in (ua.get("terms") or {}).items():
            row[k] = v
        for k, v in (ua.get("constraints") or {}).items():
            row[f"constraint: {k}"] = v
        row["recovered_from"] = ua.get("recovered_from")
        row["invalid"] = ua.get("invalid", "")
        row["eval_s"] = ua.get("eval_s")
        row["busy_s"] = ua.get("busy_s")
        dur = t.duration
        row["duration_s"] = dur.total_seconds() if dur is not None else None
        rows.append(row)
    return rows


def write_trials(rows: list, path: str) -> "pyarrow.Table":
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    cols = {k: [r.get(k) for r in rows] for k in keys}
    table = pa.table({k: pa.array(v, type=pa.string() if k in ("state", "invalid") else None) for k, v in cols.items()})
    atomic_write(path, lambda tmp: pq.write_table(table, tmp), suffix=".tmp")
    return table


def best_scenario_text(recipe, params: dict | None, out: "str | None" = None) -> str:
    """The tuned scenario (base + recipe [set] + best parameters) as TOML for ``dobtsmc simulate``.

    ``params=None``: no trial beat the base design, and the text is the base design itself.  ``out``: the
    folder the text is written into; a user plant's ``plant.file`` is written relative to it (move the
    folder with the plant file and it still runs; :func:`dobtsmc.scenario.relative_files`).
    """
    if params is None:
        sc = load_scenario(recipe.scenario, [])
        head = (
            f"# `dobtsmc tune` (recipe {recipe.name}): no trial beat the base design on the robustness set,\n"
            "# so this is the base design (the recipe's base and [set]), unchanged.\n"
        )
    else:
        sc = load_scenario(recipe.scenario, recipe.sets(params))
        head = f"# Tuned by `dobtsmc tune` (recipe {recipe.name}); the parameters searched:\n" + "".join(
            f"#   {k} = {v!r}\n" for k, v in params.items()
        )
    data = sc.data if out is None else relative_files(sc.data, out)
    return head + "# Run as is: dobtsmc simulate best.toml --out results\n" + tomli_w.dumps(data)


def plot_history(rows: list, path: str) -> None:
    from ...plotting import pyplot as _plt

    plt = _plt()
    done = [r for r in rows if r["state"] == "COMPLETE"]
    fig, ax = plt.subplots(figsize=(6.0, 3.4), dpi=100)
    if done:
        x = np.array([r["number"] for r in done])
        y = np.array([r["value"] for r in done], float)
        feas = np.array([bool(r["feasible"]) for r in done])
        ax.plot(x[feas], y[feas], "o", ms=4, color="tab:blue", label="feasible")
        ax.plot(x[~feas], y[~feas], "x", ms=4, color="tab:red", label="infeasible (penalty)")
        ax.step(x, np.minimum.accumulate(y), where="post", color="k", lw=1.2, label="best so far")
        if np.all(y > 0):
            ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def importances(recipe, study, rows: list) -> tuple:
    """Parameter importances: ``optuna.importance`` (PED-ANOVA) on feasible trials, else |Spearman rho|.

    Returns ``(method, {label: importance})``.
    """
    done = [r for r in rows if r["state"] == "COMPLETE" and r["feasible"]]
    labels = [e.label for e in recipe.space]
    if len(done) >= 4 and len(labels) > 1:
        try:
            import warnings

            import optuna

            feasible = [
                t
                for t in study.get_trials(deepcopy=False)
                if t.state.name == "COMPLETE" and (t.user_attrs.get("score") or {}).get("feasible")
            ]
            view = optuna.create_study(direction="minimize")  # in memory: the feasible trials only
            view.add_trials(feasible)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                imp = optuna.importance.get_param_importances(
                    view, evaluator=optuna.importance.PedAnovaImportanceEvaluator()
                )
            return (
                "optuna.importance.PedAnovaImportanceEvaluator on the feasible trials (fANOVA needs scikit-learn)",
                dict(imp),
            )
        except Exception as exc:  # noqa: BLE001 - fall back below, and say so
            fallback = f"|Spearman rho| with log(value) (optuna.importance failed: {type(exc).__name__})"
    else:
        fallback = "|Spearman rho| with log(value)"
    out = {}
    y = np.array([r["value"] for r in done], float)
    for lab in labels:
        x = np.array([r[lab] for r in done], float)
        out[lab] = _spearman(x, np.log(np.abs(y) + 1e-300)) if len(done) > 2 else float("nan")
    return fallback, out


def _spearman(x, y):
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    if np.std(rx) == 0 or np.std(ry) == 0:
        return 0.0
    return float(abs(np.corrcoef(rx, ry)[0, 1]))


def plot_importance(method: str, imp: dict, path: str) -> None:
    from ...plotting import pyplot as _plt

    plt = _plt()
    labels = list(imp)
    vals = [0.0 if not math.isfinite(imp[k]) else imp[k] for k in labels]
    fig, ax = plt.subplots(figsize=(6.0, 0.5 * len(labels) + 1.2), dpi=100)
    ax.barh(range(len(labels)), vals, color="tab:blue")
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_title(method, fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ----------------------------------------------------------------------------- report
SUMMARY = (("x1_band_abs", "median"), ("x1_band_abs", "q0.95"), ("x1_band_abs", "max"), ("u_tv_per_s", "median"))


def band_threshold(recipe, band: str) -> tuple:
    """``(threshold, where it comes from)`` for counting the runs whose ``band`` is too wide: the bound of the
    recipe's constraint ``max(band) <= b`` when it has one, else the scenario's ``metrics.settle_band``."""
    for t in recipe.constraints:
        if t.metric == band and t.stat == "max" and t.bound and t.bound[0] == "le" and not t.where:
            return float(t.bound[1]), f"the constraint max({band}) <= {t.bound[1]:g}"
    b = float(read_sections(recipe.scenario).metrics.settle_band)
    return b, f"metrics.settle_band = {b:g}"


def _summary_stats(values, where=(), threshold=None):
    """The summary rows of one group of runs: ``{label: statistic}`` (``"n/a: ..."`` where fewer than half of
    the runs have a finite value: no median, quantile or worst of the few), the count of runs beyond
    ``threshold = (value, source)`` and the runs."""
    from ..study.summary import not_counted

    out = {}
    band = "e1_band_abs" if "e1_band_abs" in values else "x1_band_abs"  # a reference: the tracking error's band
    for metric, stat in SUMMARY:
        metric = band if metric == "x1_band_abs" else metric
        if metric in values:
            t = Term(
                metric,
                "quantile" if stat.startswith("q") else stat,
                float(stat[1:]) if stat[0] == "q" else 0.5,
                1.0,
                where=where,
            )
            v = selected(t, values)
            n_fin = sum(1 for x in v if x is not None and math.isfinite(x))
            n_failed = sum(1 for x in v if x is None)
            na = not_counted(len(v), n_fin, len(v) - n_fin - n_failed, n_failed)
            out[f"{stat}({metric})"] = na or statistic(t, v)
    v = selected(Term(band, "max", 0.5, 1.0, where=where), values) if band in values else []
    if threshold is not None:
        b, source = threshold
        out[f"runs with {band} > {b:g} ({source}) or failed"] = sum(1 for x in v if x is None or not x <= b)
    out["runs"] = len(v)
    return out


def _context(recipe):
    from ..metric_table import scenario_context

    return scenario_context(recipe.scenario, recipe.controller)


def term_units(recipe, best: dict) -> dict:
    """The unit of every objective term and constraint of ``best`` (its labels), from the metric table."""
    from ..metric_table import column_unit

    ctx = _context(recipe)
    out = {t.label: column_unit(t.metric, ctx) for t in recipe.terms}
    labels = {t.label: t.metric for t in recipe.constraints}
    for key in best["constraints"]:
        label = key.rsplit(" ", 2)[0]
        if label in labels:
            out[key] = column_unit(labels[label], ctx)
    return out


def _summary_tables(recipe, base_vals, best_vals):
    """One base-vs-best table for the whole set, and one per grid value of the set."""
    groups = [((), "all runs")]
    for ax in recipe.study.grid:
        groups += [(((ax.label, v),), f"{ax.label} = {v}") for v in ax.values]
    band = "e1_band_abs" if "e1_band_abs" in best_vals else "x1_band_abs"
    threshold = band_threshold(recipe, band)
    from ..metric_table import column_unit

    ctx = _context(recipe)
    lines = []
    for where, title in groups:
        bs, ts = _summary_stats(base_vals, where, threshold), _summary_stats(best_vals, where, threshold)
        rows = [[k, _stat_unit(k, ctx, column_unit), bs[k], ts[k]] for k in bs]
        lines += ["", f"{title}:", ""] + _table(rows, ["", "unit", "base", "best"])
    return lines


def _stat_unit(label: str, ctx, column_unit) -> str:
    """The unit of a summary row ``stat(metric)`` (counts have none)."""
    if "(" not in label or label.startswith("runs"):
        return ""
    return column_unit(label[label.index("(") + 1 : label.index(")")], ctx)


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return "inf" if math.isinf(v) else ("nan" if math.isnan(v) else f"{v:.4g}")
    return str(v)


def _table(rows, head):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_fmt(x).replace("|", "\\|") for x in r) + " |" for r in rows]  # a label's "|"
    return lines


def write_outputs(recipe, study, out: str, base_vals: dict, timing: dict, validation: dict, report=None) -> tuple:
    """Write every output file; returns ``(best, base)`` score dicts.  ``report``: a callable (told if Bokeh
    is missing) to also write ``report.html`` (:mod:`dobtsmc.plotting.html.tune`), ``None`` to skip it."""
    rows = trial_rows(recipe, study)
    write_trials(rows, os.path.join(out, "trials.parquet"))
    best_t = study.best_trial
    plot_history(rows, os.path.join(out, "history.png"))
    method, imp = importances(recipe, study, rows)
    plot_importance(method, imp, os.path.join(out, "importance.png"))
    from .score import run_values

    import pyarrow.parquet as pq

    best_tab = pq.read_table(os.path.join(out, "trials", f"trial-{best_t.number:05d}", "results.parquet"))
    best_vals = run_values(best_tab, recipe.controller)
    best, base = score(recipe, best_vals, base_vals), score(recipe, base_vals, base_vals)
    best["base_wins"] = base["base_wins"] = not best["value"] < base["value"]
    toml = best_scenario_text(recipe, None if best["base_wins"] else best_t.params, out)
    atomic_write_text(os.path.join(out, "best.toml"), toml)
    text = report_markdown(recipe, best_t, best, base, best_vals, base_vals, timing, validation, method, imp, rows)
    atomic_write_text(os.path.join(out, "report.md"), text)
    atomic_write_text(os.path.join(out, "timing.json"), json.dumps(timing, indent=2) + "\n")
    if report is not None:
        from ...plotting.html.tune import tune_report

        tune_report(
            recipe.name,
            rows,
            (method, imp),
            (best, base),
            _parameter_rows(recipe, best_t),
            out,
            log=report,
            units=term_units(recipe, best),
        )
    return best, base


def report_markdown(
    recipe,
    best_t,
    best: dict,
    base: dict,
    best_vals: dict,
    base_vals: dict,
    timing: dict,
    validation: dict,
    method: str,
    imp: dict,
    rows: list,
) -> str:
    """The text of report.md."""
    n_done = sum(r["state"] == "COMPLETE" for r in rows)
    n_fail = sum(r["state"] == "FAIL" for r in rows)
    lines = [
        f"# Tuning {recipe.name}: best design vs base",
        "",
        recipe.description,
        "",
        f"{n_done} complete trials ({n_fail} interrupted and re-run), sampler {recipe.sampler}, seed "
        f"{recipe.seed}; robustness set: {recipe.study.n_runs} runs of {recipe.controller} (study seed "
        f"{recipe.study.seed}). {_verdict(best_t, best, base)}",
        "",
        *_budget_lines(recipe, n_done),
        "## Parameters",
        "",
    ]
    lines += _table(_parameter_rows(recipe, best_t), ["parameter", "base", "best trial", "searched (range)"])
    lines += ["", "## Objective and constraints over the robustness set (same runs)", ""]
    units = term_units(recipe, best)
    orow = [[f"term {k}", units.get(k, ""), base["terms"][k], best["terms"][k]] for k in best["terms"]]
    orow += [
        [f"constraint {k}", units.get(k, ""), base["constraints"].get(k), v] for k, v in best["constraints"].items()
    ]
    orow += [
        ["objective", "", base["objective"], best["objective"]],
        ["feasible", "", str(base["feasible"]), str(best["feasible"])],
    ]
    lines += _table(orow, ["", "unit", "base", "best trial"])
    lines += ["", "## Summary (robustness set)"] + _summary_tables(recipe, base_vals, best_vals)
    if validation:
        lines += [
            "",
            f"## Fresh validation set: {validation['samples']} samples per grid value, study seed {validation['seed']}",
        ]
        lines += _summary_tables(recipe, validation["base"]["values"], validation["best"]["values"])
    lines += ["", "## Parameter importance", "", f"Method: {method}.", ""]
    lines += _table(
        [[k, v] for k, v in sorted(imp.items(), key=lambda kv: -np.nan_to_num(kv[1]))], ["parameter", "importance"]
    )
    lines += ["", "## Timing (this call)", ""] + _timing_lines(timing)
    lines += ["", "Bounds and results are measured on the runs of the set; they are not proofs.", ""]
    return "\n".join(lines)


def _budget_lines(recipe, n_done: int) -> list:
    """A warning paragraph when fewer trials ran than docs/design.md recommends."""
    msg = budget_warning(recipe, n_done)
    return [f"**Warning**: {msg}.", ""] if msg else []


def _verdict(best_t, best: dict, base: dict) -> str:
    """The report's one-line answer: which design best.toml holds, and why."""
    trial = f"trial {best_t.number}, value {best['value']:.5g}"
    if best.get("base_wins"):
        return (
            f"**No trial beat the base design**: the best, {trial}, does not improve on the base's value "
            f"{base['value']:.5g} on the same runs; best.toml is the base design, unchanged"
            f"{'' if base['feasible'] else ' (INFEASIBLE: it violates a constraint too)'}."
        )
    feas = "feasible" if best["feasible"] else "INFEASIBLE: no trial met every constraint"
    return f"Best: {trial} ({feas}), better than the base's {base['value']:.5g} on the same runs; best.toml holds it."


BOUND_NEAR = 0.02  # a best value this close to a search bound (fraction of the range, log-scaled if searched so)


def near_bound(entry, x: float) -> "str | None":
    """``"at the lower bound 0.01"`` when ``x`` lies within :data:`BOUND_NEAR` of the width of ``entry``'s
    search range from one of its ends (in log space for a ``log`` entry), else ``None``: the search may
    have wanted to go further."""
    lo, hi, x = float(entry.low), float(entry.high), float(x)
    if entry.log and lo > 0 and x > 0:
        lo, hi, x = math.log(lo), math.log(hi), math.log(x)
    width = hi - lo
    if not width > 0:
        return None
    if x - lo <= BOUND_NEAR * width:
        return f"at the lower bound {entry.low:g}"
    if hi - x <= BOUND_NEAR * width:
        return f"at the upper bound {entry.high:g}"
    return None


def _shown(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_shown(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.4g}"
    return json.dumps(v)


def _parameter_rows(recipe, best_t) -> list:
    """One row per searched parameter: its label, the base's and the best's value of the key it sets (the
    same form: a ``pole`` entry's ``c`` list for both), and the searched number with its range, flagged when
    it lies at a bound (:func:`near_bound`)."""
    import copy

    rows, data = [], copy.deepcopy(recipe.scenario)
    for e in recipe.space:
        bv = get_key(recipe.scenario, e.key)
        x = best_t.params[e.label]
        ((_, best_value),) = e.sets(x, data)
        if e.index is not None:
            bv, best_value = bv[e.index], best_value[e.index]
        flag = near_bound(e, x)
        searched = f"{_shown(float(x))} in [{e.low:g}, {e.high:g}]" + (f" ({flag})" if flag else "")
        if e.kind == "scale":
            searched = f"x {searched}"
        rows.append([e.label, _shown(bv), _shown(best_value), searched])
    return rows


def _timing_lines(tm):
    if not tm.get("trials"):
        return ["No trial ran in this call."]
    loop = tm["loop_s"]
    over = tm["ask_s"] + tm["tell_s"]
    rows = [
        ["trials run", tm["trials"]],
        ["workers", tm["workers"]],
        ["wall of the trial loop (s)", loop],
        ["trials per minute", 60.0 * tm["trials"] / loop],
        ["optimiser + storage (ask + tell) / loop", over / loop],
        ["trial evaluation (run_study: runs, parts, summary) / loop", tm["eval_s"] / loop],
        ["worker time in runs / (workers x loop)", tm["busy_s"] / (tm["workers"] * loop)],
        ["wall incl. the base set and executor start (s)", tm["wall_s"]],
    ]
    return _table(rows, ["", ""])

"""Section 4.2 of the paper: the EHA study, Figs. 8-13 look-alikes and every ``eha.*`` claim.

:func:`reproduce_eha` runs the built-in scenario ``eha`` (our default reading) in the deployed
mode (``sim.observer = "discrete"``, as the step API, C and FMU run it; the verdicts' basis), the
same in the scenario's continuous mode (the paper's Simulink block) and the idealised reference,
and the alternatives the paper leaves open; writes ``fig8_position.png`` ... ``fig13_pressures.png``
(of the deployed runs) and returns the claims (paper value, our three values, verdict, why) and
the choices made where the paper is silent, each with its measured effect.  Every number in the
returned text is measured by this run; nothing is copied from a previous run.
The verdict rule is in :mod:`.eha_claims`.
"""

from __future__ import annotations

import os

from ..plotting.paper import eha_figures
from .eha_claims import CLAIMS, MODES, TOL_FACTOR, VERDICT_BASIS, choices_readings, choices_settings, deployable_text
from .eha_runs import CONTINUOUS_SETS, DEPLOYED_SETS, FIGURES, PAPER_C, PRINTED_ALPHA, Runs, idealised_sets
from .eha_runs import declare, measured, stats

# the names tests and users import from here (the constants of the reading, the statistics of one run)
__all__ = [
    "CONTINUOUS_SETS",
    "DEPLOYED_SETS",
    "FIGURES",
    "MODES",
    "PAPER_C",
    "PRINTED_ALPHA",
    "TOL_FACTOR",
    "VERDICT_BASIS",
    "idealised_sets",
    "mode_rule",
    "reproduce_eha",
    "stats",
]


def reproduce_eha(out_dir, progress=None, *, workers=1, scenario: str = "eha") -> dict:
    """Reproduce Section 4.2: figures into ``out_dir`` and every ``eha.*`` claim.

    Parameters
    ----------
    out_dir : path
        Folder for ``fig8_position.png`` ... ``fig13_pressures.png`` (created).
    progress : callable(str), optional
        Called with a short message at each step.
    workers : int, None or callable, optional
        Processes for the closed loops (default 1: this process; ``None``: the usable cores,
        which needs the ``if __name__ == "__main__":`` guard in a script, as a sweep does), or
        a map-like callable ``workers(func, iterable)``; the results do not depend on it.
    scenario : str, optional
        The scenario the section runs: the built-in ``eha`` (default) or a file building on it, such as
        docs/examples/eha_physical.toml (the EHA written as physics, its chain form derived).

    Returns
    -------
    dict
        ``{"claims": [{"id", "paper", "obtained", "verdict", "note", "values"}, ...],
        "choices": [str, ...], "figures": [file name, ...], "summary": [str, ...],
        "numbers": {...}}``; each claim's ``obtained`` gives the deployable default's value
        (``sim.observer = "discrete"``, as deployed), the continuous mode's (the paper's
        Simulink block, the scenario's default) and the idealised reference's; ``values``
        holds each as ``<mode>_value``, the ratios and the two other verdicts; the verdict is
        the deployable default's.  The figures (of the deployable default) are file names
        inside ``out_dir`` (as :mod:`.reproduce` links them); ``numbers`` holds the measured
        statistics behind the text (SI units).
    """
    say = progress or (lambda msg: None)
    os.makedirs(out_dir, exist_ok=True)
    with Runs(say, workers, scenario) as runs:
        tree = declare(runs, say)
        queued = len(runs.jobs)
        say(f"EHA: figures, and {queued} closed-loop runs" + (" on the process pool" if runs.futures else ""))
        figures = eha_figures(out_dir, runs.kept, tree["deployable"]["dobtsmc"]["window"], FIGURES)  # pool works
        m = measured(runs, tree)
    say(f"EHA: claims ({runs.count} closed-loop runs)")
    claims = [make(m).as_dict() for make in CLAIMS]
    return {
        "claims": claims,
        "choices": choices_readings(m) + choices_settings(m),
        "figures": figures,
        "summary": _summary(m),
        "numbers": m.numbers(),
    }


def mode_rule() -> str:
    """The rule of which observer mode each EHA value comes from (report.md's tolerance rules and summary)."""
    return (
        "Every EHA value called deployable, and every EHA verdict, comes from the deployed mode "
        f"(`{' '.join('--set ' + s for s in DEPLOYED_SETS)}`: each observer updated at the samples from the held "
        "measurement, as the step API, the exported C and the FMU run it). Beside it each claim gives the "
        f"continuous mode's value and verdict (`{' '.join('--set ' + s for s in CONTINUOUS_SETS)}`, the built-in "
        "scenario's default, kept for the paper's reproduction: the observer integrated with the plant in the "
        "RK4 stages, as the paper's Simulink block) and the idealised reference's."
    )


def _summary(m):
    """What the EHA verdicts are based on (a paragraph of the report)."""
    return [
        "Every EHA claim shows three values. **Deployable** (the verdict's basis): the built-in `eha` scenario in "
        f"the deployed mode (`{' '.join('--set ' + s for s in DEPLOYED_SETS)}`), sgn(sigma) from measured signals "
        f"only ({deployable_text(m)}). **Continuous**: the same with the built-in scenario's default "
        '`sim.observer = "continuous"` (the observer integrated with the plant, the paper\'s Simulink block). '
        "**Idealised** reference (the former default): the exact sgn(sigma) of eq. (49) with the noise-free x3' "
        f"of the simulated plant, which no sensor gives, no actuator limit and the common gain {m.common_gain:g} "
        f"for every controller, continuous observer (`{' '.join('--set ' + s for s in idealised_sets(m.scenario))}`). "
        f"The verdict uses the {VERDICT_BASIS} default; the note gives the other two verdicts by the same rule. "
        "The figures show the deployable default.",
        mode_rule(),
    ]

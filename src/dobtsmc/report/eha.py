"""Section 4.2 of the paper: the EHA study, Figs. 8-13 look-alikes and every ``eha.*`` claim.

:func:`reproduce_eha` runs the built-in scenario ``eha`` (our default reading) and the
alternatives the paper leaves open, writes ``fig8_position.png`` ... ``fig13_pressures.png``
and returns the claims (paper value, our value, verdict, why) and the choices made
where the paper is silent, each with its measured effect.  Every number in the
returned text is measured by this run; nothing is copied from a previous run.
The verdict rule is in :mod:`.eha_claims`.
"""

from __future__ import annotations

import os

from ..plotting.paper import eha_figures
from .eha_claims import CLAIMS, TOL_FACTOR, choices_readings, choices_settings, deployable_text
from .eha_runs import FIGURES, PAPER_C, PRINTED_ALPHA, Runs, idealised_sets, measure, stats

# the names tests and users import from here (the constants of the reading, the statistics of one run)
__all__ = ["FIGURES", "PAPER_C", "PRINTED_ALPHA", "TOL_FACTOR", "idealised_sets", "reproduce_eha", "stats"]


def reproduce_eha(out_dir, progress=None) -> dict:
    """Reproduce Section 4.2: figures into ``out_dir`` and every ``eha.*`` claim.

    Parameters
    ----------
    out_dir : path
        Folder for ``fig8_position.png`` ... ``fig13_pressures.png`` (created).
    progress : callable(str), optional
        Called with a short message at each step.

    Returns
    -------
    dict
        ``{"claims": [{"id", "paper", "obtained", "verdict", "note", "values"}, ...],
        "choices": [str, ...], "figures": [file name, ...], "summary": [str, ...],
        "numbers": {...}}``; each claim's ``obtained`` gives the deployable default's value
        and the idealised reference's, ``values`` both numbers and the idealised verdict;
        the verdict is the deployable default's.  The figures are file names inside
        ``out_dir`` (as :mod:`.reproduce` links them); ``numbers`` holds the measured
        statistics behind the text (SI units).
    """
    say = progress or (lambda msg: None)
    os.makedirs(out_dir, exist_ok=True)
    runs = Runs(say)
    m = measure(runs, say)
    say(f"EHA: figures and claims ({runs.count} closed-loop runs)")
    figures = eha_figures(out_dir, runs.kept, m.window, FIGURES)
    claims = [make(m).as_dict() for make in CLAIMS]
    return {
        "claims": claims,
        "choices": choices_readings(m) + choices_settings(m),
        "figures": figures,
        "summary": _summary(m),
        "numbers": m.numbers(),
    }


def _summary(m):
    """What the EHA verdicts are based on (a paragraph of the report)."""
    return [
        "Every EHA claim shows two values. **Deployable** (the built-in `eha` scenario, the verdict's basis): "
        f"sgn(sigma) from measured signals only ({deployable_text(m)}). **Idealised** reference (the former "
        "default): the exact sgn(sigma) of eq. (49) with the noise-free x3' of the simulated plant, which no sensor "
        f"gives, no actuator limit and the common gain {m.common_gain:g} for every controller "
        f"(`{' '.join('--set ' + s for s in idealised_sets(m.scenario))}`). The verdict uses the deployable "
        "default; the note gives the idealised verdict by the same rule.",
    ]

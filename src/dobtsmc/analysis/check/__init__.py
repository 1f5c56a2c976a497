"""Design checks: the paper's conditions against a scenario and one measured run (``dobtsmc check``).

The paper's proofs need (Sec. 2-3):

* ``p^n + c_n p^(n-1) + ... + c_2 p + c_1`` Hurwitz (below eq. 7, eq. 37);
* ``alpha_k`` in (0, 1) and, for the full-order surface, the exponent rule of eq. (8)
  (``n = 2``) / eq. (37) (any ``n``): ``alpha_n = alpha``, ``alpha_{n+1} = 1``,
  ``alpha_{k-1} = alpha_k alpha_{k+1} / (2 alpha_{k+1} - alpha_k)``;
* Assumption 1 (eq. 2): ``|d_i| <= phi_i``, ``|d_i'| <= rho_i``;
* Assumption 2: the observed mismatched disturbance has a bounded derivative of the
  order the observer needs, with the Lipschitz constant ``L`` of eq. (15) / (35): with
  ``N = n + 1`` observer states per channel (eq. 34) that is ``|d_i^(N-1)| <= L``
  (``n = 2``: ``|d1''| <= L``, eq. 18's last line);
* the switching gain ``rho_n + k_T + eta`` with ``k_T >= T phi_n`` and ``eta > 0``
  (eq. 7 / eq. 23), i.e. ``gain > rho_n + T phi_n``.

The bounds ``phi``, ``rho`` and the derivative bound are *measured* on one simulated run
(the recorded true lumped disturbances, by finite differences); they are not proven
bounds.  Where the paper is silent (how fast to sample) the rules below are choices,
documented in docs/design.md.  The library never prints: :func:`format_table` gives text.

The package, one job per module: :mod:`.report` (:class:`CheckItem`, :class:`CheckReport`),
:mod:`.conditions` (what the design must satisfy before any run: ``c`` Hurwitz, the exponents),
:mod:`.bounds` (the bounds measured on the run), :mod:`.assumptions` (Assumptions 1 and 2 and
the switching gain against them), :mod:`.sampling` (the sampling period against the design's
rates), :mod:`.settle` (the settle time and why it is NaN), :mod:`.info` (the model and the
estimator the run rests on), :mod:`.internal` (a physical plant's internal and zero dynamics), :mod:`.suggestions` (what a failing check suggests), :mod:`.runs`
(:func:`check_design`: the order of the checks, the run), :mod:`.text` (:func:`format_table`).
A new check is an item function in the module of its kind (or a new one), called from
:func:`.runs.check_design` / :func:`.runs.run_checks`, its suggestion in :mod:`.suggestions`.
"""

from __future__ import annotations

from .assumptions import COARSE, assumption1_item, assumption2_item, gain_item
from .bounds import (
    REF_HELD,
    expression_on_grid,
    fd_derivative,
    measured_bounds,
    prefilter_derivative,
    reference_bounds,
    reference_derivative,
)
from .conditions import ALPHA_TOL, alpha_item, controller_keys, hurwitz_item
from .info import estimator_item, model_item
from .internal import held_output, internal_item
from .report import FAIL, INFO, NOTE, PASS, SKIP, WARN, CheckItem, CheckReport
from .runs import check_design, run_checks
from .sampling import SAMPLING_FAIL, SAMPLING_PASS, sampling_item
from .settle import settle_item
from .suggestions import SUGGEST_MARGIN, pole_c
from .text import format_table

__all__ = [
    "ALPHA_TOL",
    "COARSE",
    "FAIL",
    "INFO",
    "NOTE",
    "PASS",
    "REF_HELD",
    "SAMPLING_FAIL",
    "SAMPLING_PASS",
    "SKIP",
    "SUGGEST_MARGIN",
    "WARN",
    "CheckItem",
    "CheckReport",
    "alpha_item",
    "assumption1_item",
    "assumption2_item",
    "check_design",
    "controller_keys",
    "estimator_item",
    "expression_on_grid",
    "fd_derivative",
    "format_table",
    "gain_item",
    "held_output",
    "hurwitz_item",
    "internal_item",
    "measured_bounds",
    "model_item",
    "pole_c",
    "prefilter_derivative",
    "reference_bounds",
    "reference_derivative",
    "run_checks",
    "sampling_item",
    "settle_item",
]

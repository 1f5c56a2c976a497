"""Observers: the finite-time DOB (any order) and the tanh ESO."""

from .dob import dob_coefficients, dob_deriv, differentiate
from .eso import eso_deriv, eso_rate

__all__ = ["dob_coefficients", "dob_deriv", "differentiate", "eso_deriv", "eso_rate"]

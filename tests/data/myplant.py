"""A user plant in canonical form (eq. 33): the numerical example written by a user."""

import math


def f(x, t):
    return -2.0 * x[0] - x[1] + math.exp(x[0])


def g(x, t):
    return 1.0

"""Where the tests are: the tests folder and the repository (tests live in folders mirroring the package)."""

import os

TESTS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(TESTS)
DATA = os.path.join(TESTS, "data")

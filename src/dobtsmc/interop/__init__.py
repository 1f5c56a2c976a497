"""Bridges to other tools.  Each submodule imports its tool lazily; install the matching extra.

* :mod:`dobtsmc.interop.control`: the controller and the plant as discrete
  python-control systems (``pip install dobtsmc[control]``).
"""

__all__ = []

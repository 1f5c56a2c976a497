"""The C prefix of every exported name (``P.h``, ``P_step``, ``P_STATE_LEN``): one rule for the C export and the FMU."""

from __future__ import annotations

import re

from ..errors import ConfigError

__all__ = ["check_prefix"]

_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}")


def check_prefix(prefix: str, key: str = "--prefix") -> None:
    """Refuse a prefix that is not a C identifier of at most 40 characters, or that starts with ``_``.

    Every exported name is ``prefix_...`` at file scope (macros ``PREFIX_...``), and C99 (7.1.3)
    reserves identifiers that begin with an underscore at file scope (with ``__`` or ``_`` and a
    capital letter, everywhere): such a prefix could collide with the compiler's own names.
    """
    if not (isinstance(prefix, str) and _IDENT.fullmatch(prefix)):
        raise ConfigError(
            key,
            prefix,
            "must be a C identifier of at most 40 characters starting with a letter (letters, digits, _; "
            "a leading _ is reserved by C99 7.1.3)",
        )

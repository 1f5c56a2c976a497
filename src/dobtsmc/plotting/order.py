"""Display order of table values of mixed type (numbers first, by value; then text)."""

from __future__ import annotations

__all__ = ["display_key"]


def display_key(x: object) -> tuple:
    """Sort key: numbers (not bools) by value, then everything else by its text."""
    is_num = isinstance(x, (int, float)) and not isinstance(x, bool)
    return (0, x, "") if is_num else (1, 0, str(x))

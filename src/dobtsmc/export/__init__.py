"""Taking the controller out of Python: C99 export (and an FMU built from it)."""

from .cexport import export_controller, translate

__all__ = ["export_controller", "translate"]

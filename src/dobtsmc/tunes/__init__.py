"""Built-in tuning recipes (``dobtsmc tune NAME``)."""

__all__ = []

"""Built-in tuning recipes (``dobtsmc tune NAME``)."""

"""Taking a controller out of Python: C99 sources (``dobtsmc export``) and an FMI 2.0 FMU (:mod:`.fmu`)."""

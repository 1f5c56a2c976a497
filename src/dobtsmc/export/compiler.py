"""The C compiler: the one place that finds it and runs it (the C in the loop, the FMU's binary and its
header probe all compile through here).

Every shared object is built with :data:`SHARED_FLAGS` (C99, ``-O2``, position independent), so the library
the simulator loads for the C in the loop and the one an FMU ships are compiled the same way; the FMU adds
:data:`HIDDEN` (only the FMI functions, which its wrapper marks visible, are exported), while the C in the
loop needs ``P_init`` / ``P_step`` visible to ctypes.  Failures raise ``error`` (the caller's exception class: the FMU's
:class:`~dobtsmc.export.fmu.FmuBuildError`, the C in the loop's ``RuntimeError``) with the command and the
compiler's own message.
"""

from __future__ import annotations

import os
import shutil
import subprocess

__all__ = ["SHARED_FLAGS", "HIDDEN", "find_compiler", "run_tool", "compile_shared", "compile_program"]

SHARED_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")
HIDDEN = ("-fvisibility=hidden",)


def find_compiler(cc: str) -> "str | None":
    """The path of the C compiler ``cc`` (a name on ``PATH`` or a path), or None when there is none."""
    return shutil.which(cc)


def run_tool(cmd: "list[str]", what: str, error: type = RuntimeError) -> str:
    """Run ``cmd``; its standard output, or ``error`` naming ``what`` failed, the command and its stderr."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise error(f"{what} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
    return proc.stdout


def compile_shared(
    cc: str, sources: "list[str]", out: str, include: str, what: str, error: type = RuntimeError, extra: tuple = ()
) -> str:
    """``sources`` compiled and linked into the shared object ``out`` (:data:`SHARED_FLAGS` and ``extra``,
    ``-I include``, ``-lm``); returns ``out``."""
    run_tool([cc, *SHARED_FLAGS, *extra, "-I", include, "-o", out, *sources, "-lm"], what, error)
    return out


def compile_program(cc: str, source: str, out: str, include: str, what: str, error: type = RuntimeError) -> str:
    """``source`` compiled into the executable ``out`` (C99, ``-I include``); returns ``out``."""
    run_tool([cc, "-std=c99", "-I", include, "-o", out, source], what, error)
    return os.path.abspath(out)

"""A result written at once (simulate, reproduce, export): into a temporary folder beside ``--out``,
moved into place only on success."""

from __future__ import annotations

import os

from ..errors import ConfigError
from . import moves, target
from .manifest import MANIFEST, write_manifest
from .paths import anchor, fail
from .signals import signals_deferred
from .temporary import TMP_MARKER, clean_stale, make_temporary, remove_temporary

__all__ = ["OutputFolder"]


class OutputFolder:
    """Write into a temporary folder beside ``out``; move it into place only on success.

    Parameters
    ----------
    out : path
        The result folder (see :mod:`dobtsmc.outdir` for what is refused).
    command : str
        The command writing it (``"simulate"``, ``"reproduce"``, ``"export"``), kept in its manifest.
    overwrite : bool
        Replace an unchanged previous result folder of ``command`` as a whole.

    Nothing half-written is left behind if anything fails; :meth:`commit` raises
    :class:`~dobtsmc.ConfigError` (one line) if the folder cannot be put in place.
    """

    def __init__(self, out: "str | os.PathLike", command: str, *, overwrite: bool = False) -> None:
        self.shown = os.fspath(out) if isinstance(out, (str, os.PathLike)) else out
        self.command = command
        self.out = target.check_target(out, command, overwrite=overwrite)
        self.overwrite = overwrite
        self.anchor = anchor(os.path.dirname(self.out))
        self.cleaned = clean_stale(self.anchor)
        self.tmp = None
        try:
            with signals_deferred():  # a Ctrl-C while it is made takes effect once self.tmp names it
                self.tmp = make_temporary(self.anchor, command)
        except OSError as exc:
            fail(self.shown, f"cannot be written ({exc.strerror or exc})")
        except KeyboardInterrupt:  # before the `with` block: nobody else would remove it
            if self.tmp is not None:
                self.discard()
            raise

    def path(self, name: str) -> str:
        """Where the entry ``name`` of the result is written (inside the temporary folder)."""
        return os.path.join(self.tmp, name)

    def files(self) -> list:
        """``[(name, bytes)]`` of what is in the folder (top level; folders summed)."""
        out = []
        for name in sorted(os.listdir(self.tmp)):
            full = os.path.join(self.tmp, name)
            if name in (TMP_MARKER, MANIFEST):
                continue
            size = (
                os.path.getsize(full)
                if not os.path.isdir(full)
                else sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(full) for f in fs)
            )
            out.append((name, size))
        return out

    def commit(self) -> None:
        """Move the finished folder into place (replacing an allowed previous one).

        Ctrl-C (SIGINT) and SIGTERM arriving meanwhile take effect once the folder is complete."""
        try:
            with signals_deferred(f"interrupted after {self.shown} was written in full"):
                write_manifest(self.tmp, self.command)
                target.check_target(self.shown, self.command, overwrite=self.overwrite)  # filled meanwhile?
                os.makedirs(os.path.dirname(self.out), exist_ok=True)
                os.unlink(self.path(TMP_MARKER))  # from here on it is the result, no temporary
                if not os.path.isdir(self.out):
                    moves.move(self.tmp, self.out)
                elif self.overwrite and os.listdir(self.out):
                    moves.replace(self.tmp, self.out, self.command)
                else:  # empty when checked; filled by another run since: refused entry by entry
                    moves.fill(self.tmp, self.out)
        except ConfigError:
            self.discard()
            raise
        except OSError as exc:
            self.discard()
            fail(self.shown, f"could not be written ({exc.strerror or exc}); nothing was written")
        except BaseException:
            self.discard()
            raise

    def discard(self) -> None:
        """Remove the temporary folder (nothing of this run is kept)."""
        with signals_deferred():  # a second Ctrl-C never leaves half a temporary behind
            remove_temporary(self.tmp, self.command)

    def __enter__(self) -> "OutputFolder":
        return self

    def __exit__(self, et, ev, tb) -> bool:
        if et is None:
            self.commit()
            return False
        self.discard()
        if isinstance(ev, OSError):  # a full disk, a vanished folder: one line, nothing half-written
            fail(self.shown, f"could not be written ({ev.strerror or ev}); nothing was written")
        return False

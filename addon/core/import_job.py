"""Reading volumes for import as a job that runs in the calling thread or in a worker thread.

No bpy here: the operator hands the job plain paths and options; the job reads and checks every
source (``importing.read_for_import``: the readers, the label counts, the content hash) while
Blender's interface stays usable; the Blender objects are made afterwards, on the main thread,
from ``job.result``. ``cancel()`` stops the read at its next progress report (a fraction of a
second: the readers report every 64 MiB, slice or chunk) and nothing is kept.
"""

from __future__ import annotations

from collections.abc import Callable

from . import importing
from .worker import WorkerJob


class ImportCancelled(Exception):
    """The import was cancelled before it finished."""


class ImportJob(WorkerJob):
    """Read ``paths`` (each a file or folder) as ``kind`` with the read ``options``; ``run()`` here or
    ``start()`` a worker. ``fraction`` (0..1) and ``message`` may be read from any thread; ``log``
    gets a line per stage and about one a second."""

    thread_name = "cdray-import"

    def __init__(self, paths, kind=None, unit_scale=None, options=None, *, log: Callable[[str], None] | None = None):
        if not paths:
            raise ValueError("no file or folder to import")
        super().__init__(log)
        self.paths = [str(p) for p in paths]
        self.kind = kind
        self.unit_scale = importing.placement.DEFAULT_UNIT_SCALE if unit_scale is None else float(unit_scale)
        self.options = dict(options or {})
        self.result: list | None = None
        self.failed_path: str | None = None

    def run(self) -> list:
        """Read every path; returns [importing.ImportedVolume]. Raises ``ImportCancelled`` or the
        first reader error (``failed_path`` names its source)."""
        import cdray.io

        try:
            out = []
            n = len(self.paths)
            for k, path in enumerate(self.paths):
                if self._cancel.is_set():
                    raise ImportCancelled("cancelled")
                what = f"{path} ({k + 1}/{n})" if n > 1 else path
                self._say(f"reading {what}", force=True)

                def progress(fraction, message, k=k, what=what):
                    self.fraction = (k + fraction) / n
                    self._say(f"{message or 'reading'} {what}: {100.0 * self.fraction:.0f} %")
                    return not self._cancel.is_set()

                self.failed_path = path
                try:
                    out.append(
                        importing.read_for_import(
                            path, self.kind, self.unit_scale, options=self.options, progress=progress
                        )
                    )
                except cdray.io.ReadCancelled:
                    raise ImportCancelled("cancelled") from None
                self.failed_path = None
            self.fraction = 1.0
            self.result = out
            self._say(f"read {n} volume{'s' * (n != 1)}", force=True)
            return out
        finally:
            self._done.set()

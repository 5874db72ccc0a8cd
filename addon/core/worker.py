"""The one way a long add-on job runs: ``run()`` in the calling thread (background Blender), or
``start()`` on a daemon worker thread that the main thread polls (``done``, then ``result`` or
``error``). ``fraction`` (0..1) and ``message`` may be read from any thread; ``log`` gets the
stage lines and about one progress line a second. Subclasses (job.RenderJob,
import_job.ImportJob) define ``run()``, which must set ``_done`` when it ends."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Self


class WorkerJob:
    thread_name = "cdray-job"

    def __init__(self, log: Callable[[str], None] | None = None):
        self.log = log
        self.fraction = 0.0
        self.message = "waiting"
        self.error: BaseException | None = None
        self._cancel = threading.Event()
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_log = 0.0

    def run(self) -> object:
        raise NotImplementedError(f"{type(self).__name__} must define run()")  # WorkerJob is a base class

    def cancel(self) -> None:
        """Ask the job to stop at its next progress report."""
        self._cancel.set()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def start(self) -> Self:
        """Run in a daemon worker thread; poll ``done`` (then ``result`` or ``error``)."""
        if self._thread is not None:
            raise RuntimeError("the job was started already")
        self._thread = threading.Thread(target=self._run_catching, name=self.thread_name, daemon=True)
        self._thread.start()
        return self

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the worker (True when it ended)."""
        if self._thread is None:
            return self.done
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def _run_catching(self) -> None:
        try:
            self.run()
        except BaseException as exc:  # handed to the main thread, which reports it
            self.error = exc

    def _say(self, text: str, force: bool = False) -> None:
        self.message = text
        now = time.monotonic()
        if self.log is not None and (force or now - self._last_log >= 1.0):
            self._last_log = now
            self.log(text)

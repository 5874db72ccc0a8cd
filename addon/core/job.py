"""One render of cdray volumes from a camera (the add-on's *cast*), as a job that runs in the
calling thread or in a worker thread.

Names: a ``cdray.Scene`` here is a *prepared* volume (``prepared_scene``, ``volume_scene``), never
a Blender scene. No bpy here: the add-on gathers everything a render needs from Blender on the main thread into
``VolumeTask`` values (plain strings, numbers, arrays) and a ``cdray.Camera``; the job then reads
the volumes (``core.source.open_source``, through the cache), prepares their ``cdray.Scene``
(kept in the cache entry's ``derived``, so moving the camera never prepares again) and renders,
all with the GIL released in the C++ parts. Blender data is written afterwards, on the main
thread, from ``job.result``.

Progress: the render's ``progress(done, total)`` callback runs on the thread that renders (the
worker); it stores the progress in the job and returns False once ``cancel()`` was called, which
stops the render within ``progress_interval`` seconds (``cdray.Cancelled``).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import buffers
from . import source as _source
from .worker import WorkerJob

#: Prepared scenes kept per cache entry (each key: mode, threshold, labels, matrix).
MAX_PREPARED_PER_VOLUME = 4
_PREPARED_KEY = "cdray.prepared_scenes"
_prepared_lock = threading.Lock()


class JobCancelled(Exception):
    """The job was cancelled before it finished."""


@dataclass
class VolumeTask:
    """What a worker needs to render one volume object, without touching Blender."""

    name: str  # the object's name (messages)
    stored_path: str  # obj.cdray.filepath as stored
    blend_filepath: str  # the .blend the stored path is relative to
    kind: str  # "labels" or "gray"
    recorded: Any  # core.stamp.SourceStamp or None
    mode: str  # cdray surface mode
    affine: np.ndarray  # 4x4 index -> world (the object's matrix_world)
    labels: tuple | None = None  # visible labels (label volumes)
    threshold: float | None = None  # gray volumes
    colors: dict = field(default_factory=dict)  # {label: scene-linear RGB}

    def prepared_key(self) -> tuple:
        thr = None if self.threshold is None else float(self.threshold)
        labels = None if self.labels is None else tuple(sorted(int(v) for v in self.labels))
        return (self.mode, thr, labels, np.asarray(self.affine, dtype=np.float64).tobytes())


def prepared_scene(entry, task: VolumeTask, *, make=None):
    """The ``cdray.Scene`` of ``task`` for the cache entry ``entry`` (its volume), prepared once per
    (mode, threshold, visible labels, matrix) and kept in ``entry.derived`` (the last few)."""
    import cdray

    key = task.prepared_key()
    with _prepared_lock:
        kept = entry.derived.setdefault(_PREPARED_KEY, OrderedDict())
        prepared = kept.get(key)
        if prepared is not None:
            kept.move_to_end(key)
            return prepared, False
    data = entry.volume.data
    if make is None:
        if task.threshold is not None:
            prepared = cdray.Scene(data, mode=task.mode, threshold=task.threshold, affine=task.affine)
        else:
            prepared = cdray.Scene(data, mode=task.mode, labels=list(task.labels or ()), affine=task.affine)
    else:
        prepared = make(data, task)
    release = getattr(entry.volume, "release_pages", None)
    if release is not None:  # a memory-mapped source: its pages were read, the scene holds what it needs
        release()
    with _prepared_lock:
        kept[key] = prepared
        kept.move_to_end(key)
        while len(kept) > MAX_PREPARED_PER_VOLUME:
            kept.popitem(last=False)
    return prepared, True


@dataclass
class JobResult:
    """What a finished job hands back: per volume the opened source and its render, and the merged
    buffers (``buffers.composite``)."""

    camera: Any  # cdray.Camera
    tasks: list
    opened: list  # core.source.Opened per task
    renders: list  # cdray.RenderResult per task
    merged: dict  # buffer name -> array or None
    color: np.ndarray | None  # (H, W, 3) linear colour of each pixel's label
    volume_index: np.ndarray | None  # (H, W) int32, -1 on a miss
    prepared: list  # bool per task: the scene was prepared by this job (not from the cache)
    seconds: float = 0.0

    @property
    def render(self):
        """The render as one ``cdray.RenderResult``: the core's own for one volume, else the merged
        buffers (``colors`` then holds the first volume's colours for labels it has)."""
        if len(self.renders) == 1:
            return self.renders[0]
        import cdray

        colors: dict = {}
        for t in reversed(self.tasks):
            colors.update(t.colors)
        stats = sum((r.stats for r in self.renders[1:]), self.renders[0].stats)
        return cdray.RenderResult(
            width=self.camera.width, height=self.camera.height, colors=colors, stats=stats, **self.merged
        )


class RenderJob(WorkerJob):
    """Render ``tasks`` from ``camera``; ``run()`` in this thread or ``start()`` a worker.

    ``log``: called with a line of text at each stage and about every second while rendering
    (background Blender prints them). ``on_progress(fraction, message)``: called on the rendering
    thread at every progress report; returning False cancels. Read ``fraction`` / ``message``
    from any thread.
    """

    thread_name = "cdray-cast"

    def __init__(
        self,
        tasks,
        camera,
        *,
        algorithm="cd",
        samples=1,
        outputs=(),
        threads=None,
        progress_interval=0.05,
        log: Callable[[str], None] | None = None,
        cache=None,
        on_progress: Callable[[float, str], object] | None = None,
        pixel_colors: bool = True,
    ):
        if not tasks:
            raise ValueError("no volume to cast")
        super().__init__(log)
        self.tasks = list(tasks)
        self.camera = camera
        self.algorithm = algorithm
        self.samples = int(samples)
        self.outputs = tuple(outputs)
        self.threads = threads
        self.progress_interval = float(progress_interval)
        self.on_progress = on_progress
        self.cache = cache
        self.pixel_colors = bool(pixel_colors)  # JobResult.color / volume_index (for point clouds)
        self.result: JobResult | None = None

    # --- the work -------------------------------------------------------------------------

    def _check(self) -> None:
        if self._cancel.is_set():
            raise JobCancelled("cancelled")

    def run(self) -> JobResult:
        """Read, prepare and render every volume; raises ``JobCancelled`` when cancelled and the
        readers' or the core's errors as they are."""
        import cdray

        try:
            t0 = time.perf_counter()
            n = len(self.tasks)
            opened, renders, prepared = [], [], []
            cam = self.camera
            for k, task in enumerate(self.tasks):
                self._check()
                what = f"{task.name} ({k + 1}/{n})" if n > 1 else task.name
                self._say(f"reading {what}", force=True)
                op = _source.open_source(
                    task.stored_path, task.blend_filepath, task.kind, task.recorded, owner=task.name, cache=self.cache
                )
                opened.append(op)
                self._check()
                volume_scene, fresh = prepared_scene(op.entry, task)
                prepared.append(fresh)
                if fresh:
                    self._say(f"prepared {what} in {volume_scene.prepare_seconds:.2f} s", force=True)
                self._check()

                def progress(done, total, k=k, what=what):
                    self.fraction = (k + (done / total if total else 1.0)) / n
                    self._say(
                        f"casting {what}: {100.0 * self.fraction:.0f} % ({done}/{total} tiles)", force=done == total
                    )
                    if self.on_progress is not None and self.on_progress(self.fraction, self.message) is False:
                        self._cancel.set()
                    return not self._cancel.is_set()

                try:
                    res = volume_scene.render(
                        cam,
                        self.algorithm,
                        outputs=self.outputs,
                        threads=self.threads,
                        progress=progress,
                        samples=self.samples,
                        colors=task.colors,
                        progress_interval=self.progress_interval,
                    )
                except cdray.Cancelled:
                    raise JobCancelled("cancelled") from None
                renders.append(res)
            merged, color, vindex = buffers.composite(
                renders, [t.colors for t in self.tasks], with_colors=self.pixel_colors
            )
            self.fraction = 1.0
            self.result = JobResult(
                camera=cam,
                tasks=self.tasks,
                opened=opened,
                renders=renders,
                merged=merged,
                color=color,
                volume_index=vindex,
                prepared=prepared,
                seconds=time.perf_counter() - t0,
            )
            self._say(
                f"cast {cam.width} x {cam.height} px from {len(self.tasks)} volume(s) in {self.result.seconds:.2f} s",
                force=True,
            )
            return self.result
        finally:
            self._done.set()

"""Render many volumes on a Dask cluster: thumbnails and turntables of a whole study.

    from cdray import batch

    jobs = [batch.Job(path, batch.Turntable(frames=36)) for path in paths]
    manifest = batch.run(jobs, "out/")                  # a LocalCluster on this machine
    manifest = batch.run(jobs, "out/", client=client)   # any dask.distributed.Client

A :class:`Job` is (volume file, camera or camera path, :class:`Settings`). The jobs on one volume
run as one Dask task, so the worker that takes it reads and prepares the volume once and keeps
the prepared scene while its jobs run (and for the next task on the same volume and settings:
each worker process keeps its last prepared scene). Every frame is written as a PNG (and, with
``Settings(points=True)``, the surface points as ``.npz``) under ``out/<job name>/``, and
``out/manifest.json`` lists every job: its status, files, timings, or the error that stopped it.
A job that fails (an unreadable file, a bad camera) is reported with its file and error and the
others go on. Progress shows as Dask shows it (``distributed.progress``; the dashboard of the
client's cluster shows the tasks too). The output folder must be reachable by the workers
(a shared file system on a real cluster).

``client="serial"`` runs the same tasks one after the other in this process (no Dask needed).
Dask (``pip install cdray[batch]``) is only imported when a cluster is used.
"""

from __future__ import annotations

import json
import os
import re
import time
import traceback
from collections import OrderedDict
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ._camera import look_at
from ._options import DEFAULT_OUTPUTS
from .io import volume_stem

MANIFEST = "manifest.json"
#: Names in the output folder that are the run's own (the manifest and its temporary file): no job
#: folder takes them.
RESERVED = (MANIFEST, MANIFEST + ".tmp")
#: cdray.Camera's parameters: a camera is sent to the workers as these (pybind11 objects do not pickle).
CAMERA_PARAMS = (
    "type",
    "lens",
    "sensor_width",
    "sensor_height",
    "sensor_fit",
    "shift_x",
    "shift_y",
    "ortho_scale",
    "clip_start",
    "clip_end",
    "width",
    "height",
    "pixel_aspect_x",
    "pixel_aspect_y",
)


@dataclass(frozen=True)
class Settings:
    """How a job renders. ``kind``, ``load``: ``cdray.io.load``'s kind and options (``level``,
    ``series``, ...). ``threshold``: gray volumes (default Otsu's). ``labels``: the labels shown
    (default all). ``colors``: {label: (r, g, b)} over the file's label colours. ``points``: also
    write the surface points of each frame. ``threads``: render threads per task (None: all)."""

    mode: str = "trilinear_center"
    algorithm: str = "cd"
    samples: int = 1
    kind: str | None = None
    threshold: float | None = None
    labels: tuple | None = None
    colors: dict | None = None
    points: bool = False
    threads: int | None = None
    load: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Turntable:
    """A camera path around the volume, resolved on the worker once the volume is read: ``frames``
    views at equal angles about the world z axis through the centre of the volume's bounding box,
    ``elevation`` degrees above its equator, the whole box in view (``margin``)."""

    frames: int = 36
    elevation: float = 20.0
    width: int = 512
    height: int = 512
    type: str = "ORTHO"
    lens: float = 50.0
    margin: float = 1.1

    def cameras(self, shape, affine) -> list[dict]:
        if self.frames < 1:
            raise ValueError(f"a turntable needs at least 1 frame, not {self.frames}")
        n = np.asarray(shape, dtype=np.float64)
        corners = np.array(
            [[x, y, z] for x in (-0.5, n[0] - 0.5) for y in (-0.5, n[1] - 0.5) for z in (-0.5, n[2] - 0.5)]
        )
        world = corners @ np.asarray(affine)[:3, :3].T + np.asarray(affine)[:3, 3]
        lo, hi = world.min(axis=0), world.max(axis=0)
        center, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2 * self.margin
        sensor = 36.0
        distance = radius * 3.0 if self.type == "ORTHO" else radius * self.lens / (sensor / 2) * 1.05 + radius
        out = []
        for k in range(self.frames):
            a = 2 * np.pi * k / self.frames
            e = np.radians(self.elevation)
            eye = center + distance * np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
            out.append(
                {
                    "matrix_world": look_at(eye, center).tolist(),
                    "type": self.type,
                    "lens": self.lens,
                    "sensor_width": sensor,
                    "ortho_scale": 2 * radius,
                    "clip_start": max(1e-6, distance - 1.5 * radius),
                    "clip_end": distance + 1.5 * radius,
                    "width": self.width,
                    "height": self.height,
                }
            )
        return out


@dataclass(frozen=True)
class Job:
    """One volume file rendered from ``cameras``: a ``cdray.Camera``, a dict of its parameters
    (``matrix_world`` + keywords), a list of those (a camera path), or a :class:`Turntable`.
    ``name``: the output folder (default: the file's stem), a folder of its own under the output
    folder: characters other than letters, digits and ``._+-`` become ``_``, a name taken by an
    earlier job gets ``-2``, ``-3``, ...; a ValueError refuses a name that is only dots (``.``,
    ``..``) or one of ``RESERVED`` (the manifest's)."""

    volume: str
    cameras: object
    settings: Settings = field(default_factory=Settings)
    name: str | None = None

    def __post_init__(self):
        if self.name is not None:
            if not isinstance(self.name, str):
                raise TypeError(f"a job's name must be a str or None, not {type(self.name).__name__}")
            if self.name and _folder(self.name) is None:
                raise ValueError(
                    f"job name {self.name!r} cannot be an output folder of its own: names of only dots "
                    f"and {', '.join(RESERVED)} are refused"
                )


def camera_spec(camera) -> dict:
    """The parameters of a ``cdray.Camera`` (or a dict of them, checked) as plain data."""
    if isinstance(camera, dict):
        spec = dict(camera)
        if "matrix_world" not in spec:
            raise ValueError("a camera dict needs 'matrix_world'")
    else:
        spec = {k: getattr(camera, k) for k in CAMERA_PARAMS}
        spec["matrix_world"] = camera.matrix_world
    spec["matrix_world"] = np.asarray(spec["matrix_world"], dtype=np.float64).tolist()
    return spec


def _stem(path: str) -> str:
    name = os.path.basename(os.path.normpath(path))
    return volume_stem(name) or name


def _folder(name: str) -> str | None:
    """``name`` as a folder name inside the output folder, or None when it cannot be one (only
    dots, empty, or a name of ``RESERVED``, compared as a case-insensitive file system would)."""
    base = re.sub(r"[^\w.+-]+", "_", name)
    return None if not base.strip(".") or base.casefold() in RESERVED else base


def _names(jobs) -> list[str]:
    """Each job's folder: its name or its file's stem ("volume" when the stem is no folder name),
    made unique (case-insensitively) with -2, -3, ..."""
    taken: set[str] = set()
    out = []
    for job in jobs:
        base = _folder(job.name or _stem(job.volume)) or "volume"
        name, k = base, 1
        while name.casefold() in taken:
            k += 1
            name = f"{base}-{k}"
        taken.add(name.casefold())
        out.append(name)
    return out


# --- on the worker ----------------------------------------------------------------------------

#: Prepared scenes this process keeps: {key: (volume, scene)}, the most recent last.
_PREPARED: OrderedDict = OrderedDict()
KEEP_PREPARED = 1


def _prepared(path: str, settings: Settings):
    import cdray
    import cdray.io

    st = os.stat(path)
    key = (
        os.path.abspath(path),
        st.st_size,
        st.st_mtime_ns,
        json.dumps(settings.load, sort_keys=True),
        settings.kind,
        settings.mode,
        settings.threshold,
        settings.labels,
    )
    if key in _PREPARED:
        _PREPARED.move_to_end(key)
        return _PREPARED[key] + (False,)
    while len(_PREPARED) >= max(1, KEEP_PREPARED):  # free the oldest before preparing the next
        _PREPARED.popitem(last=False)
    vol = cdray.io.load(path, kind=settings.kind, **settings.load)
    if vol.kind == "gray":
        threshold = vol.otsu_threshold() if settings.threshold is None else settings.threshold
        scene = cdray.Scene(vol.data, mode=settings.mode, threshold=threshold, affine=vol.affine)
    else:
        labels = list(settings.labels) if settings.labels is not None else None
        scene = cdray.Scene(vol.data, mode=settings.mode, labels=labels, affine=vol.affine)
    _PREPARED[key] = (vol, scene)
    return vol, scene, True


def _colors(vol, settings: Settings) -> dict:
    colors = {k: tuple(v.color) for k, v in vol.labels.items() if v.color is not None}
    colors.update({int(k): tuple(v) for k, v in (settings.colors or {}).items()})
    return colors


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def _render_job(task: dict) -> dict:
    import cdray
    from cdray._png import write_png

    settings: Settings = task["settings"]
    record = {
        "name": task["name"],
        "volume": task["volume"],
        "status": "failed",
        "error": None,
        "frames": 0,
        "images": [],
        "points": [],
        "settings": asdict(settings),
    }
    t0 = time.perf_counter()
    try:
        vol, scene, fresh = _prepared(task["volume"], settings)
        record.update(
            shape=list(vol.shape),
            kind=vol.kind,
            labels=sorted(int(v) for v in scene.labels) if vol.kind == "labels" else [],
            prepared=fresh,
            prepare_seconds=float(scene.prepare_seconds) if fresh else 0.0,
        )
        cams = task["cameras"]
        if isinstance(cams, Turntable):
            cams = cams.cameras(vol.shape, vol.affine)
        folder = Path(task["out"]) / task["name"]
        folder.mkdir(parents=True, exist_ok=True)
        outputs = DEFAULT_OUTPUTS if settings.points else ("shaded",)  # the points need position, normal, label
        images, points = [], []
        colors = _colors(vol, settings)
        for k, spec in enumerate(cams):
            spec = dict(spec)
            cam = cdray.Camera(np.asarray(spec.pop("matrix_world")), **spec)
            res = scene.render(
                cam,
                settings.algorithm,
                outputs=outputs,
                threads=settings.threads,
                samples=settings.samples,
                colors=colors,
            )
            png = folder / f"frame_{k:04d}.png"
            write_png(png, res.shaded)
            images.append(f"{task['name']}/{png.name}")
            if settings.points:
                cloud = res.point_cloud()
                npz = folder / f"frame_{k:04d}_points.npz"
                np.savez(npz, position=cloud.position, normal=cloud.normal, label=cloud.label, color=cloud.color)
                points.append(f"{task['name']}/{npz.name}")
        record.update(status="ok", frames=len(images), images=images, points=points)
    except Exception as exc:  # reported in the manifest; the other jobs go on
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=6)
    record["seconds"] = time.perf_counter() - t0
    record["worker"] = _worker_name()
    return record


def render_group(tasks: list[dict]) -> list[dict]:
    """Run the jobs of one volume (one Dask task): read and prepare once, render every job."""
    return [_render_job(t) for t in tasks]


# --- on the client ----------------------------------------------------------------------------


def _tasks(jobs, out) -> list[list[dict]]:
    for job in jobs:
        if not isinstance(job, Job):
            raise TypeError(f"jobs must be cdray.batch.Job, not {type(job).__name__}")
    groups: OrderedDict = OrderedDict()
    for index, (job, name) in enumerate(zip(jobs, _names(jobs), strict=True)):
        cams = job.cameras
        if not isinstance(cams, Turntable):
            cams = [camera_spec(c) for c in (cams if isinstance(cams, (list, tuple)) else [cams])]
        settings = job.settings if isinstance(job.settings, Settings) else Settings(**job.settings)
        task = {
            "index": index,
            "name": name,
            "volume": os.fspath(job.volume),
            "cameras": cams,
            "settings": settings,
            "out": os.fspath(out),
        }
        key = (os.path.abspath(task["volume"]), repr(replace(settings, colors=None, points=False, samples=1)))
        groups.setdefault(key, []).append(task)
    return list(groups.values())


def run(jobs, out, *, client=None, show_progress: bool = True, n_workers: int | None = None) -> dict:
    """Render ``jobs`` into the folder ``out``; returns the manifest (also written to
    ``out/manifest.json``). ``client``: a ``dask.distributed.Client``; None: a ``LocalCluster``
    of ``n_workers`` processes (one thread each) made for this run and closed after it;
    ``"serial"``: in this process, no Dask. ``show_progress``: Dask's progress bar."""
    jobs = list(jobs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    groups = _tasks(jobs, out.resolve())
    t0 = time.perf_counter()
    if client == "serial":
        results = [render_group(g) for g in groups]
        where = "serial"
    else:
        results, where = _run_dask(groups, client, show_progress, n_workers)
    records = [
        r | {"index": t["index"]} for g, rs in zip(groups, results, strict=True) for t, r in zip(g, rs, strict=True)
    ]
    records.sort(key=lambda r: r["index"])
    manifest = {
        "cdray": _version(),
        "created": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "cluster": where,
        "seconds": time.perf_counter() - t0,
        "ok": sum(r["status"] == "ok" for r in records),
        "failed": sum(r["status"] != "ok" for r in records),
        "jobs": [{k: v for k, v in r.items() if k != "index"} for r in records],
    }
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1, default=str) + "\n")
    os.replace(tmp, out / MANIFEST)
    return manifest


def _version() -> str:
    try:
        import cdray

        return cdray.__version__
    except ImportError:  # pragma: no cover - cdray's core missing
        return "?"


def _failed(task: dict, error: str) -> dict:
    return {
        "name": task["name"],
        "volume": task["volume"],
        "status": "failed",
        "error": error,
        "frames": 0,
        "images": [],
        "points": [],
        "settings": asdict(task["settings"]),
    }


def _run_dask(groups, client, show_progress, n_workers):
    try:
        from distributed import Client, LocalCluster, progress
    except ImportError as exc:
        raise ImportError(
            f"cdray.batch needs dask.distributed on a cluster: pip install 'cdray[batch]' ({exc})"
        ) from None
    own = client is None
    cluster = None
    if own:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [
            client.submit(render_group, g, key=f"cdray-{g[0]['name']}-{g[0]['index']}", pure=False) for g in groups
        ]
        if show_progress:
            progress(futures)
        results = []
        for g, fut in zip(groups, futures, strict=True):
            try:
                results.append(fut.result())
            except Exception as exc:  # the task itself died (a worker lost): every job of it failed
                error = f"{type(exc).__name__}: {exc}"
                results.append([_failed(t, error) for t in g])
        info = client.scheduler_info() if hasattr(client, "scheduler_info") else {}
        return results, str(info.get("address", "dask"))
    finally:
        if cluster is not None:  # made here: closed here
            client.close()
            cluster.close()


def main(argv=None) -> int:
    """``python -m cdray.batch FOLDER --out DIR``: a turntable of every volume in FOLDER."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("folder")
    ap.add_argument("--out", required=True)
    ap.add_argument("--frames", type=int, default=36)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--mode", default="trilinear_center")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    import cdray.io

    paths = []
    for p in sorted(Path(args.folder).iterdir()):
        try:
            cdray.io.format_of(p)
        except ValueError:
            continue
        paths.append(p)
    jobs = [
        Job(str(p), Turntable(frames=args.frames, width=args.size, height=args.size), Settings(mode=args.mode))
        for p in paths
    ]
    client = None
    if args.scheduler:
        from distributed import Client

        client = Client(args.scheduler)
    manifest = run(jobs, args.out, client=client, n_workers=args.workers)
    for job in manifest["jobs"]:
        print(
            f"{job['name']}: {job['status']}" + (f" ({job['error']})" if job["error"] else f", {job['frames']} frames")
        )
    return 0 if manifest["failed"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())

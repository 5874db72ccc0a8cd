"""Very large volumes end to end: a Visible-Human-sized uint8 label volume (2048 x 1216 x 409,
1.02e9 voxels) written to disk in every format cdray reads, then per format, each in a fresh
process: import (``cdray.io.load``), prepare (``cdray.Scene``), the first 1920 x 1080 frame, and
the peak memory of each step; and the same through the Blender add-on (import + cast from a
1920 x 1080 camera, then a second cast that reuses the prepared scene), against the target of
issue 12: a peak of at most the source's bytes + 1.2 bytes per voxel above Blender's baseline.

Memory: each case runs in a fresh subprocess; after its libraries are imported it records VmRSS
as the baseline and resets the high-water mark (``/proc/self/clear_refs`` = 5) before each step;
a step's peak is VmHWM - baseline at its end (memory-mapped file pages that were touched count,
as the kernel counts them). Times are wall clock (the steps use every core).

    python bench/large_volume.py --full     # 2048 x 1216 x 409 (about 7 GB of files in --work)
    python bench/large_volume.py --quick    # 512 x 304 x 102, the same steps (CI smoke run)

Writes bench/results/large_volume[_quick].{json,md,png}; the volume files go to --work
(default build/large_volume) and are deleted afterwards unless --keep.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import ROOT, cdray, env_md, environment, fmt, md_table, ortho_camera, plt, write_json, write_md

FULL_SHAPE = (2048, 1216, 409)
QUICK_SHAPE = (512, 304, 102)
SPACING = (0.33, 0.33, 1.0)  # mm, as the Visible Human's anatomical images
ORIGIN = (-337.0, -200.0, -204.0)
FRAME = (1920, 1080)
TARGET_EXTRA = 1.2  # bytes per voxel above the source's bytes (issue 12)
VIEW = (0.48, -0.71, 0.52)


def affine() -> np.ndarray:
    a = np.diag([*SPACING, 1.0])
    a[:3, 3] = ORIGIN
    return a


# ----------------------------------------------------------------------------------------------
# the volume and its files
# ----------------------------------------------------------------------------------------------
def blobs(shape, n=24, seed=12):
    """Ellipsoids with labels 1..n (regions, as a segmentation): (centre, radii, label) in voxels."""
    rng = np.random.default_rng(seed)
    s = np.asarray(shape, float)
    return [(rng.uniform(0.15, 0.85, 3) * s, rng.uniform(0.04, 0.18, 3) * s, k + 1) for k in range(n)]


def slab(shape, z0, z1, shapes) -> np.ndarray:
    """Slices z0..z1 of the label volume, [x, y, z] Fortran order."""
    nx, ny, _ = shape
    out = np.zeros((nx, ny, z1 - z0), np.uint8, order="F")
    for c, r, label in shapes:
        lo = np.maximum(np.floor(c - r).astype(int), [0, 0, z0])
        hi = np.minimum(np.ceil(c + r).astype(int) + 1, [nx, ny, z1])
        if np.any(hi <= lo):
            continue
        x, y, z = (
            np.arange(lo[a], hi[a], dtype=np.float32)[tuple(slice(None) if b == a else None for b in range(3))]
            for a in range(3)
        )
        inside = ((x - c[0]) / r[0]) ** 2 + ((y - c[1]) / r[1]) ** 2 + ((z - c[2]) / r[2]) ** 2 <= 1.0
        view = out[lo[0] : hi[0], lo[1] : hi[1], lo[2] - z0 : hi[2] - z0]
        view[inside] = label
    return out


def slabs(shape, step=16):
    shapes = blobs(shape)
    for z0 in range(0, shape[2], step):
        z1 = min(z0 + step, shape[2])
        yield z0, z1, slab(shape, z0, z1, shapes)


def write_all(folder: Path, shape, formats) -> dict:
    """Write the volume in each format; {format: (path, seconds to write)}. The raw stream (x
    fastest) is made once into the .npy, and every other file is written from it in slabs."""
    folder.mkdir(parents=True, exist_ok=True)
    A = affine()
    lps = np.diag([-1.0, -1.0, 1.0, 1.0]) @ A
    out = {}
    t0 = time.perf_counter()
    npy = folder / "vol.npy"
    arr = np.lib.format.open_memmap(npy, mode="w+", dtype=np.uint8, shape=shape, fortran_order=True)
    for z0, z1, piece in slabs(shape):
        arr[:, :, z0:z1] = piece
    arr.flush()
    out["npy"] = (npy, time.perf_counter() - t0)
    data = np.load(npy, mmap_mode="r")

    def stream(fh):
        for z0 in range(0, shape[2], 16):
            fh.write(np.asfortranarray(data[:, :, z0 : z0 + 16]).tobytes(order="F"))

    def timed(name, fn):
        if name in formats:
            t = time.perf_counter()
            out[name] = (fn(), time.perf_counter() - t)
            print(f"[large_volume] wrote {name} in {out[name][1]:.1f} s", flush=True)

    def nifti(path, opener):
        import nibabel as nib

        hdr = nib.Nifti1Header()
        hdr.set_data_shape(shape)
        hdr.set_data_dtype(np.uint8)
        hdr.set_sform(A, code=1)
        hdr.set_qform(A, code=1)
        hdr.set_intent("label")
        hdr["vox_offset"] = 352
        with opener(path, "wb") as fh:
            fh.write(hdr.binaryblock + b"\0" * 4)
            stream(fh)
        return path

    def nrrd():
        path = folder / "vol.nrrd"
        dirs = " ".join("(" + ",".join(repr(float(v)) for v in lps[:3, i]) + ")" for i in range(3))
        head = (
            "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\n"
            f"sizes: {shape[0]} {shape[1]} {shape[2]}\nspace directions: {dirs}\nkinds: domain domain domain\n"
            f"encoding: raw\nspace origin: ({','.join(repr(float(v)) for v in lps[:3, 3])})\n\n"
        )
        with open(path, "wb") as fh:
            fh.write(head.encode())
            stream(fh)
        return path

    def mhd():
        path = folder / "vol.mhd"
        with open(folder / "vol.raw", "wb") as fh:
            stream(fh)
        path.write_text(
            "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
            "CompressedData = False\nTransformMatrix = -1 0 0 0 -1 0 0 0 1\n"
            f"Offset = {lps[0, 3]!r} {lps[1, 3]!r} {lps[2, 3]!r}\n"
            f"ElementSpacing = {SPACING[0]} {SPACING[1]} {SPACING[2]}\n"
            f"DimSize = {shape[0]} {shape[1]} {shape[2]}\nElementType = MET_UCHAR\nElementDataFile = vol.raw\n"
        )
        return path

    def zarr_image():
        import zarr

        path = folder / "vol.zarr"
        group = zarr.open_group(str(path), mode="w", zarr_format=3)
        z = group.create_array("0", shape=shape[::-1], chunks=(16, 256, 256), dtype="u1")
        for z0 in range(0, shape[2], 16):
            z[z0 : z0 + 16] = np.asarray(data[:, :, z0 : z0 + 16]).transpose(2, 1, 0)
        axes = [{"name": a, "type": "space", "unit": "millimeter"} for a in "zyx"]
        transforms = [
            {"type": "scale", "scale": list(SPACING[::-1])},
            {"type": "translation", "translation": list(ORIGIN[::-1])},
        ]
        group.attrs["ome"] = {
            "version": "0.5",
            "multiscales": [{"axes": axes, "datasets": [{"path": "0", "coordinateTransformations": transforms}]}],
        }
        return path

    def tiff():
        import tifffile

        path = folder / "vol.tif"
        pages = (np.ascontiguousarray(data[:, :, k].T) for k in range(shape[2]))
        tifffile.imwrite(path, data=pages, shape=shape[::-1], dtype=np.uint8)
        return path

    def dicom():
        sys.path[:0] = [str(ROOT / "tests" / "io"), str(ROOT / "tests")]  # medical_writers, reference
        from medical_writers import write_dicom_series

        sub = folder / "dicom"
        for z0 in range(0, shape[2], 64):  # slabs, so the writer never holds the whole volume
            piece = np.asarray(data[:, :, z0 : z0 + 64])
            a = A.copy()
            a[:3, 3] = A[:3, :3] @ [0, 0, z0] + A[:3, 3]
            write_dicom_series(
                sub,
                piece,
                a,
                stored_dtype=np.uint8,
                series_uid="1.2.826.0.1.3680043.10.1237.1",
                frame_of_reference="1.2.826.0.1.3680043.10.1237.2",
                prefix=f"s{z0:04d}_",
            )
        return sub

    timed("nii", lambda: nifti(folder / "vol.nii", open))
    timed("nii.gz", lambda: nifti(folder / "vol.nii.gz", lambda p, m: gzip.open(p, m, compresslevel=1)))
    timed("nrrd", nrrd)
    timed("mhd", mhd)
    timed("ome-zarr", zarr_image)
    timed("tiff", tiff)
    timed("dicom", dicom)
    return out


# ----------------------------------------------------------------------------------------------
# one case in a fresh process
# ----------------------------------------------------------------------------------------------
def _status(field: str) -> int:
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
    return -1


def _reset_peak() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _preload_readers():
    import importlib

    for mod in ("nibabel", "nrrd", "tifffile", "zarr", "pydicom"):
        try:
            importlib.import_module(mod)
        except ImportError:
            pass


def _camera(shape, affine_, scale=1.0):
    a = np.diag([scale, scale, scale, 1.0]) @ affine_
    return ortho_camera(shape, VIEW, size=FRAME[0], height=FRAME[1], affine=a)


def child_core(args: dict) -> dict:
    import cdray.io

    _preload_readers()
    base = _status("VmRSS")
    steps = {}
    _reset_peak()
    t = time.perf_counter()
    vol = cdray.io.load(args["path"])
    steps["import"] = {"seconds": time.perf_counter() - t, "peak": _status("VmHWM") - base}
    _reset_peak()
    t = time.perf_counter()
    scene = cdray.Scene(vol.data, mode=args["mode"], affine=vol.affine)
    steps["prepare"] = {"seconds": time.perf_counter() - t, "peak": _status("VmHWM") - base}
    cam = _camera(vol.shape, vol.affine)
    _reset_peak()
    t = time.perf_counter()
    res = scene.render(cam, outputs=("shaded", "depth"))
    steps["first frame"] = {"seconds": time.perf_counter() - t, "peak": _status("VmHWM") - base}
    return {
        "steps": steps,
        "voxels": int(np.prod(vol.shape)),
        "source_bytes": int(vol.data.nbytes),
        "memory_mapped": vol.memory_mapped,
        "scene_nbytes": int(scene.nbytes),
        "hits": int(np.isfinite(res.depth).sum()),
        "kind": vol.kind,
        "labels": len(vol.labels),
    }


def child_addon(args: dict) -> dict:
    resources = tempfile.mkdtemp(prefix="cdray-bench-blender-")
    os.environ["BLENDER_USER_RESOURCES"] = resources
    try:
        import bpy

        sys.path.insert(0, str(ROOT / "tests" / "addon"))
        from addon_env import enable_dev_addon

        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        addon = enable_dev_addon(bpy)
        api = addon.api
        _preload_readers()
        import cdray.io  # noqa: F401 (loaded before the baseline is taken, as the readers are)

        scene = bpy.context.scene
        cam_obj = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
        scene.collection.objects.link(cam_obj)
        scene.camera = cam_obj
        scene.render.resolution_x, scene.render.resolution_y = FRAME
        scene.render.resolution_percentage = 100
        base = _status("VmRSS")
        steps = {}
        _reset_peak()
        t = time.perf_counter()
        obj = api.import_volume(args["path"], unit_scale=0.001)
        steps["import"] = {"seconds": time.perf_counter() - t, "peak": _status("VmHWM") - base}
        cam = _camera(tuple(obj.cdray.shape), np.array(obj.matrix_world))
        from mathutils import Matrix

        cam_obj.matrix_world = Matrix(np.asarray(cam.matrix_world).tolist())
        cam_obj.data.type = "ORTHO"
        cam_obj.data.ortho_scale = cam.ortho_scale
        cam_obj.data.clip_start, cam_obj.data.clip_end = cam.clip_start, cam.clip_end
        _reset_peak()
        t = time.perf_counter()
        res = api.cast_camera(outputs=tuple(args["outputs"]))
        steps["prepare + first frame"] = {"seconds": time.perf_counter() - t, "peak": _status("VmHWM") - base}
        hits = int((res.render.label != 0).sum())
        del res  # as a script that casts again would: the first result's buffers go
        _reset_peak()
        t = time.perf_counter()
        api.cast_camera(outputs=tuple(args["outputs"]))
        steps["second frame"] = {"seconds": time.perf_counter() - t, "peak": _status("VmHWM") - base}
        vol = addon.volumes.load_volume(obj)
        return {
            "steps": steps,
            "voxels": int(np.prod(vol.shape)),
            "source_bytes": int(vol.data.nbytes),
            "memory_mapped": vol.memory_mapped,
            "hits": hits,
            "notes": obj.cdray.import_notes,
        }
    finally:
        shutil.rmtree(resources, ignore_errors=True)


def run_case(path: Path, where: str, mode: str, outputs, python: str) -> dict:
    args = {"path": str(path), "where": where, "mode": mode, "outputs": list(outputs)}
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in [str(Path(cdray.__file__).resolve().parent.parent), env.get("PYTHONPATH", "")] if p
    )
    r = subprocess.run(
        [python, __file__, "--child", json.dumps(args)], capture_output=True, text=True, env=env, timeout=3600
    )
    if r.returncode != 0:
        return {"error": (r.stderr or r.stdout)[-1500:]}
    return json.loads(r.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------
def verdict(ok: bool, quick: bool) -> str:
    # At the quick size (1.6e7 voxels) the 1920 x 1080 frame's buffers outweigh the volume: the
    # target, in bytes per voxel, is judged at the full size only.
    return "- (judged at --full)" if quick else "PASS" if ok else "FAIL"


def report(res: dict, quick: bool) -> str:
    sfx = " [quick]" if quick else ""
    shape = res["shape"]
    voxels = int(np.prod(shape))
    L = [
        f"# Very large volumes end to end{sfx}",
        "",
        f"`python bench/large_volume.py {'--quick' if quick else '--full'}`: a {' x '.join(map(str, shape))} uint8 "
        f"label volume ({voxels:.3g} voxels, {voxels / 2**30:.2f} GiB) in each format; {FRAME[0]} x {FRAME[1]} frames, "
        f"mode {res['mode']}. Peak = high-water mark above the process's baseline during the step, in GiB "
        f"and bytes per voxel. Target (issue 12, through the add-on): peak <= source bytes + {TARGET_EXTRA} B/voxel.",
        "",
        env_md(res["env"]),
        "",
        "## cdray (Python): import, prepare, first frame",
        "",
    ]
    rows = []
    for name, case in res["core"].items():
        if "error" in case:
            rows.append([name, "error: " + case["error"].splitlines()[-1][:80]] + [""] * 7)
            continue
        s = case["steps"]
        rows.append(
            [name, fmt(res["written"][name]["seconds"]), "yes" if case["memory_mapped"] else "no"]
            + [
                f"{fmt(s[k]['seconds'])} s / {s[k]['peak'] / 2**30:.2f} GiB ({s[k]['peak'] / voxels:.2f} B/vx)"
                for k in ("import", "prepare", "first frame")
            ]
        )
    L.append(md_table(["format", "write s", "mmap", "import", "prepare", "first frame"], rows))
    L += [
        "",
        f"## Through the Blender add-on (bpy {res.get('bpy', '?')}): import + cast "
        f"(outputs {', '.join(res['outputs'])})",
        "",
    ]
    rows = []
    for name, case in res["addon"].items():
        if "error" in case:
            rows.append([name, "error: " + case["error"].splitlines()[-1][:80]] + [""] * 4)
            continue
        s = case["steps"]
        peak = max(v["peak"] for v in s.values())
        limit = case["source_bytes"] + TARGET_EXTRA * case["voxels"]
        rows.append(
            [name, "yes" if case["memory_mapped"] else "no"]
            + [
                f"{fmt(s[k]['seconds'])} s / {s[k]['peak'] / 2**30:.2f} GiB"
                for k in ("import", "prepare + first frame", "second frame")
            ]
            + [f"{peak / voxels:.2f} B/vx", f"{limit / voxels:.2f} B/vx", verdict(peak <= limit, quick)]
        )
    L.append(
        md_table(
            [
                "format",
                "mmap",
                "import",
                "prepare + first frame",
                "second frame (scene reused)",
                "peak",
                "target",
                "result",
            ],
            rows,
        )
    )
    return "\n".join(L)


def plot(res: dict, name: str) -> None:
    p = plt()
    fig, axes = p.subplots(1, 2, figsize=(12, 4.5))
    names = [n for n, c in res["core"].items() if "error" not in c]
    x = np.arange(len(names))
    bottom = np.zeros(len(names))
    for step in ("import", "prepare", "first frame"):
        v = np.array([res["core"][n]["steps"][step]["seconds"] for n in names])
        axes[0].bar(x, v, bottom=bottom, label=step)
        bottom += v
    axes[0].set_xticks(x, names, rotation=30)
    axes[0].set_ylabel("seconds")
    axes[0].set_title("cdray: time per step")
    axes[0].legend()
    voxels = int(np.prod(res["shape"]))
    an = [n for n, c in res["addon"].items() if "error" not in c]
    peaks = [max(v["peak"] for v in res["addon"][n]["steps"].values()) / voxels for n in an]
    core = [max(v["peak"] for v in res["core"][n]["steps"].values()) / voxels for n in an]
    xa = np.arange(len(an))
    axes[1].bar(xa - 0.2, core, 0.4, label="cdray (Python)")
    axes[1].bar(xa + 0.2, peaks, 0.4, label="Blender add-on")
    axes[1].axhline(1.0 + TARGET_EXTRA, color="k", ls="--", label="target: source + 1.2 B/voxel")
    axes[1].set_xticks(xa, an, rotation=30)
    axes[1].set_ylabel("peak above baseline, bytes per voxel")
    axes[1].legend()
    fig.tight_layout()
    from common import RESULTS

    RESULTS.mkdir(parents=True, exist_ok=True)
    fig.savefig(RESULTS / f"{name}.png", dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--quick", action="store_true")
    g.add_argument("--full", action="store_true")
    g.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--work", default=str(ROOT / "build" / "large_volume"), help="folder for the volume files")
    ap.add_argument("--keep", action="store_true", help="keep the volume files")
    ap.add_argument(
        "--formats", nargs="*", default=["npy", "nii", "nrrd", "mhd", "nii.gz", "ome-zarr", "tiff", "dicom"]
    )
    ap.add_argument("--addon-formats", nargs="*", default=["npy", "nii", "nrrd", "mhd", "nii.gz", "ome-zarr"])
    ap.add_argument("--mode", default="trilinear_center")
    ap.add_argument("--outputs", nargs="*", default=["image", "points"], help="what the add-on's cast makes")
    ap.add_argument(
        "--python", default=sys.executable, help="interpreter of the child processes (with bpy for the add-on part)"
    )
    args = ap.parse_args(argv)
    if args.child:
        a = json.loads(args.child)
        print(json.dumps(child_core(a) if a["where"] == "core" else child_addon(a)))
        return 0
    shape = QUICK_SHAPE if args.quick else FULL_SHAPE
    name = "large_volume_quick" if args.quick else "large_volume"
    t0 = time.perf_counter()
    work = Path(args.work) / ("quick" if args.quick else "full")
    if work.exists():
        shutil.rmtree(work)
    try:
        written = write_all(work, shape, set(args.formats))
        res = {
            "shape": list(shape),
            "mode": args.mode,
            "outputs": args.outputs,
            "env": environment(),
            "written": {},
            "core": {},
            "addon": {},
        }
        for fmt_name, (path, sec) in written.items():
            res["written"][fmt_name] = {"path": str(path), "seconds": sec}
        for fmt_name in args.formats:
            if fmt_name in written:
                print(f"[large_volume] cdray: {fmt_name}", flush=True)
                res["core"][fmt_name] = run_case(written[fmt_name][0], "core", args.mode, args.outputs, args.python)
        try:
            import importlib.metadata as md

            res["bpy"] = md.version("bpy")
        except md.PackageNotFoundError:
            res["bpy"] = None
        if res["bpy"]:
            for fmt_name in args.addon_formats:
                if fmt_name in written:
                    print(f"[large_volume] add-on: {fmt_name}", flush=True)
                    res["addon"][fmt_name] = run_case(
                        written[fmt_name][0], "addon", args.mode, args.outputs, args.python
                    )
    finally:
        if not args.keep and work.exists():
            shutil.rmtree(work)
    res["seconds"] = time.perf_counter() - t0
    write_json(name, res)
    write_md(name, report(res, args.quick))
    plot(res, name)
    print(report(res, args.quick))
    failed = [n for n, c in {**res["core"], **res["addon"]}.items() if "error" in c]
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

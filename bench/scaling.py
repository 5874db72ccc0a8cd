"""Scaling and cost: prepare time against scipy's chessboard distance transform, peak memory
against the label array, render time and rays/s per thread against volume and image size, and
what each skip feature saves. Synthetic phantoms (the study's N = 4 sphere phantom, scaled to
n^3) at 64^3 .. 512^3 and the real volumes in ../shared/data.

Prepare: `cdray.Scene(volume)` (encode + distance transform, one thread: the core's preparation
is single-threaded) and `cdray.chessboard_distance(mask)` alone, against
`scipy.ndimage.distance_transform_cdt(volume == 0, metric="chessboard")` (scipy's convention:
distance of each nonzero element to the nearest zero, so it gets the background mask). Medians of
interleaved repeats (wall time; all are single-threaded).

Memory: tracemalloc does not see C++ allocations, so each case runs in a fresh subprocess that
loads the array from a .npy file, resets the RSS high-water mark (/proc/self/clear_refs = 5),
records VmRSS as the baseline, prepares, and reads VmHWM: peak extra = VmHWM - baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import (
    DATA,
    RESULTS,
    VIEWS,
    cdray,
    env_md,
    environment,
    fmt,
    interleaved,
    md_table,
    med,
    ortho_camera,
    plt,
    write_json,
    write_md,
)
from paper_phantoms import phantom


# ----------------------------------------------------------------------------------------------
# memory: one fresh subprocess per case
# ----------------------------------------------------------------------------------------------
def _status(field: str) -> int:
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
    return -1


def child(args: dict) -> dict:
    vol = np.load(args["path"])
    import scipy.ndimage as ndi  # noqa: F401  (imported before the baseline)

    kind, method = args["kind"], args["method"]
    thr = args.get("threshold")
    mask = None
    if method in ("cdray_distance", "scipy_cdt"):
        mask = (vol != 0) if thr is None else (vol >= thr)
        if method == "scipy_cdt":
            mask = ~mask
    affine = np.asarray(args["affine"]) if args.get("affine") is not None else None
    reset = True
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        reset = False
    base = _status("VmRSS")
    hwm0 = _status("VmHWM")
    t0 = time.perf_counter()
    if method == "cdray_scene":
        kw = {} if kind == "labels" else {"threshold": thr}
        res = cdray.Scene(vol, mode=args.get("mode", "zero_order"), affine=affine, **kw)
        nbytes = res.nbytes
        storage = str(res.storage_dtype)
    elif method == "cdray_distance":
        res = cdray.chessboard_distance(mask)
        nbytes, storage = res.nbytes, str(res.dtype)
    else:
        res = ndi.distance_transform_cdt(mask, metric="chessboard")
        nbytes, storage = res.nbytes, str(res.dtype)
    sec = time.perf_counter() - t0
    hwm = _status("VmHWM")
    after = _status("VmRSS")
    return {
        "method": method,
        "seconds": sec,
        "baseline_rss": base,
        "hwm_before": hwm0,
        "hwm": hwm,
        "rss_after": after,
        "peak_extra": hwm - base,
        "resident_extra": after - base,
        "result_nbytes": int(nbytes),
        "storage": storage,
        "array_nbytes": int(vol.nbytes),
        "voxels": int(vol.size),
        "hwm_reset": reset,
    }


def memory_case(vol: np.ndarray, method: str, kind="labels", threshold=None, affine=None, mode="zero_order") -> dict:
    with tempfile.TemporaryDirectory() as td:
        path = Path(td) / "vol.npy"
        np.save(path, np.ascontiguousarray(vol) if vol.flags.c_contiguous or vol.flags.f_contiguous else vol.copy())
        args = {
            "path": str(path),
            "method": method,
            "kind": kind,
            "threshold": threshold,
            "mode": mode,
            "affine": None if affine is None else np.asarray(affine).tolist(),
        }
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in [str(Path(cdray.__file__).resolve().parent.parent), env.get("PYTHONPATH", "")] if p
        )
        r = subprocess.run(
            [sys.executable, __file__, "--child", json.dumps(args)],
            capture_output=True,
            text=True,
            env=env,
            timeout=900,
        )
        if r.returncode != 0:
            return {"method": method, "error": r.stderr[-800:]}
        return json.loads(r.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------------------------
# prepare time
# ----------------------------------------------------------------------------------------------
def prepare_times(vol, repeats, kind="labels", threshold=None, affine=None) -> dict:
    import scipy.ndimage as ndi

    kw = {} if kind == "labels" else {"threshold": threshold}
    mask = (vol != 0) if kind == "labels" else (vol >= threshold)
    inv = ~mask
    fns = {
        "cdray_scene": lambda: cdray.Scene(vol, affine=affine, **kw),
        "cdray_distance": lambda: cdray.chessboard_distance(mask),
        "scipy_cdt_from_labels": lambda: ndi.distance_transform_cdt(
            (vol == 0) if kind == "labels" else (vol < threshold), metric="chessboard"
        ),
        "scipy_cdt": lambda: ndi.distance_transform_cdt(inv, metric="chessboard"),
    }
    # One untimed round at every size: the first large allocation of a process can wait for the
    # kernel to compact memory into huge pages (seconds at 512^3, whoever allocates first).
    t = interleaved(fns, repeats, warmup=1, cpu=True)
    # exactness check: cdray's transform equals scipy's
    a = cdray.chessboard_distance(mask)
    b = ndi.distance_transform_cdt(inv, metric="chessboard")
    out = {k: med(v) for k, v in t.items() if not k.endswith("@cpu")}  # wall
    out["cpu"] = {k[:-4]: med(v) for k, v in t.items() if k.endswith("@cpu")}
    out["repeats"] = repeats
    out["distance_equal_scipy"] = bool(np.array_equal(a, b))
    # all four run on the calling thread only: CPU time is the measure, wall is kept too
    c = out["cpu"]
    out["speedup_scene_vs_scipy"] = c["scipy_cdt_from_labels"] / c["cdray_scene"]
    out["speedup_distance_vs_scipy"] = c["scipy_cdt"] / c["cdray_distance"]
    out["speedup_scene_vs_scipy_wall"] = out["scipy_cdt_from_labels"] / out["cdray_scene"]
    # the same with the volume in x-fastest (Fortran) order, which the core stores without a transpose
    fvol = np.asfortranarray(vol)
    tf = interleaved(
        {
            "scene_F": lambda: cdray.Scene(fvol, affine=affine, **kw),
            "scipy": lambda: ndi.distance_transform_cdt(
                (vol == 0) if kind == "labels" else (vol < threshold), metric="chessboard"
            ),
        },
        max(2, repeats - 2),
        warmup=1,
        cpu=True,
    )
    out["cpu"]["cdray_scene_fortran_order"] = med(tf["scene_F@cpu"])
    out["speedup_scene_fortran_vs_scipy"] = med(tf["scipy@cpu"]) / med(tf["scene_F@cpu"])
    out["source_order"] = "C" if vol.flags.c_contiguous else ("F" if vol.flags.f_contiguous else "strided")
    return out


# ----------------------------------------------------------------------------------------------
# render
# ----------------------------------------------------------------------------------------------
def render_case(
    scene, cam, algos, threads_list, repeats, outputs=("shaded", "depth", "position", "normal", "label"), **kw
) -> dict:
    fns = {
        f"{a}|{t}": (lambda a=a, t=t: scene.render(cam, a, outputs=outputs, threads=t, **kw))
        for a in algos
        for t in threads_list
    }
    times = interleaved(fns, repeats, warmup=1, cpu=True)
    out = {}
    for a in algos:
        for t in threads_list:
            c0, w0 = time.process_time(), time.perf_counter()
            st = scene.render(cam, a, outputs=outputs, threads=t, **kw).stats
            util = (time.process_time() - c0) / (time.perf_counter() - w0)  # cores' worth the process got
            # threads=1 renders run on the calling thread: its CPU time; more threads: wall time
            s = med(times[f"{a}|{t}@cpu"]) if t == 1 else med(times[f"{a}|{t}"])
            px = cam.width * cam.height
            out[f"{a}|{t}"] = {
                "algo": a,
                "threads": t,
                "seconds": s,
                "wall_seconds": med(times[f"{a}|{t}"]),
                "stats_seconds": st.seconds,
                "pixels": px,
                "rays_cast": st.rays_cast,
                "rays_culled": st.rays_culled,
                "rays_skipped": st.rays_skipped,
                "witness_rays": st.witness_rays,
                "steps": st.steps,
                "process_cpu_per_wall": util,
                "pixel_rays_per_s_per_thread": px / s / t,
                "cast_rays_per_s_per_thread": st.rays_cast / s / t,
            }
    return out


def skip_case(scene, cam, algos, repeats) -> dict:
    combos = {
        "all on": dict(clip_to_objects=True, coherence=True),
        "no coherence": dict(clip_to_objects=True, coherence=False),
        "no clip": dict(clip_to_objects=False, coherence=True),
        "both off": dict(clip_to_objects=False, coherence=False),
    }
    fns = {}
    for a in algos:
        for name, kw in combos.items():
            fns[f"{a}|{name}"] = lambda a=a, kw=kw: scene.render(cam, a, outputs=("depth", "normal"), threads=1, **kw)
        fns[f"{a}|all outputs"] = lambda a=a: scene.render(cam, a, threads=1)
        fns[f"{a}|depth only"] = lambda a=a: scene.render(cam, a, outputs=("depth",), threads=1)
    times = interleaved(fns, repeats, warmup=1, cpu=True)
    out = {}
    ref = {}
    for a in algos:
        for name, kw in combos.items():
            r = scene.render(cam, a, outputs=("depth", "normal"), threads=1, **kw)
            st = r.stats
            if name == "all on":
                ref[a] = r.depth
            out[f"{a}|{name}"] = {
                "seconds": med(times[f"{a}|{name}@cpu"]),
                "wall_seconds": med(times[f"{a}|{name}"]),
                **{
                    k: getattr(st, k)
                    for k in (
                        "pixels",
                        "rays_cast",
                        "rays_culled",
                        "rays_skipped",
                        "witness_rays",
                        "witness_certified",
                        "steps",
                    )
                },
                "identical_depth": bool(np.array_equal(r.depth, ref[a], equal_nan=True)),
            }
        for name in ("all outputs", "depth only"):
            out[f"{a}|{name}"] = {"seconds": med(times[f"{a}|{name}@cpu"]), "wall_seconds": med(times[f"{a}|{name}"])}
    return out


# ----------------------------------------------------------------------------------------------
# the study
# ----------------------------------------------------------------------------------------------
def real_volumes():
    import cdray.io as io

    out = []
    specs = [
        ("frog_tissues.nrrd", "labels"),
        ("totalseg_example_seg.nii.gz", "labels"),
        ("totalseg_example_ct.nii.gz", "gray"),
        ("snow_microct.tif", "gray"),
    ]
    for fname, kind in specs:
        p = DATA / fname
        if not p.exists():
            continue
        try:
            v = io.load(p)
        except Exception as e:  # noqa: BLE001
            out.append({"name": fname, "error": f"{type(e).__name__}: {e}"})
            continue
        thr = None if kind == "labels" else float(v.otsu_threshold())
        out.append({"name": fname, "data": v.data, "affine": v.affine, "kind": kind, "threshold": thr})
    return out


def run(quick: bool) -> dict:
    env = environment()
    t_start = time.perf_counter()
    sizes = [64, 128, 256] if quick else [64, 128, 256, 512]
    res = {
        "benchmark": "scaling",
        "quick": quick,
        "env": env,
        "synthetic": [],
        "real": [],
        "image_sizes": [],
        "skips": [],
    }
    # 1. synthetic volumes: prepare, memory, render
    for n in sizes:
        vol, _ = phantom(4, n=n)
        rep = 3 if n >= 512 or quick else 5
        row = {"n": n, "voxels": vol.size, "label_bytes": vol.nbytes, "object_voxels": int(np.count_nonzero(vol))}
        row["prepare"] = prepare_times(vol, rep)
        row["memory"] = {m: memory_case(vol, m) for m in ("cdray_scene", "cdray_distance", "scipy_cdt")}
        scene = cdray.Scene(vol)
        row["scene_nbytes"] = scene.nbytes
        row["storage_dtype"] = str(scene.storage_dtype)
        cam = ortho_camera(vol.shape, VIEWS[0], size=512)
        row["render"] = render_case(scene, cam, ["fvt", "cd"], [1, 2], 2 if quick else (3 if n >= 512 else 5))
        res["synthetic"].append(row)
        print(
            f"[scaling] {n}^3: scene x{row['prepare']['speedup_scene_vs_scipy']:.2f} vs scipy, "
            f"cd 1t {1e3 * row['render']['cd|1']['seconds']:.1f} ms ({time.perf_counter() - t_start:.0f} s)",
            flush=True,
        )
        del scene
    # 2. image size growth at 128^3
    vol, _ = phantom(4, n=128)
    scene = cdray.Scene(vol)
    for px in [256, 512] if quick else [256, 512, 1024]:
        cam = ortho_camera(vol.shape, VIEWS[0], size=px)
        r = render_case(scene, cam, ["cd"], [1, 2], 2 if quick else 3)
        res["image_sizes"].append({"pixels_side": px, **r})
    # 3. skip features on the single sphere (N = 1) and the N = 4 phantom, 128^3
    for N in (1, 4):
        v, _ = phantom(N, n=128)
        sc = cdray.Scene(v)
        cam = ortho_camera(v.shape, VIEWS[0], size=512)
        res["skips"].append(
            {"phantom": f"N={N} spheres, 128^3", **skip_case(sc, cam, ["fvt", "cd"], 3 if quick else 5)}
        )
    # 4. real volumes
    for rv in real_volumes():
        if "error" in rv:
            res["real"].append(rv)
            continue
        vol, kind, thr, aff = rv["data"], rv["kind"], rv["threshold"], rv["affine"]
        row = {
            "name": rv["name"],
            "shape": vol.shape,
            "dtype": str(vol.dtype),
            "kind": kind,
            "threshold": thr,
            "voxels": vol.size,
            "label_bytes": vol.nbytes,
        }
        row["prepare"] = prepare_times(vol, 3 if quick else 5, kind=kind, threshold=thr, affine=aff)
        row["memory"] = {
            m: memory_case(vol, m, kind=kind, threshold=thr, affine=aff) for m in ("cdray_scene", "scipy_cdt")
        }
        kw = {} if kind == "labels" else {"threshold": thr}
        scene = cdray.Scene(vol, affine=aff, **kw)
        row["scene_nbytes"] = scene.nbytes
        row["storage_dtype"] = str(scene.storage_dtype)
        cam = ortho_camera(vol.shape, VIEWS[0], size=512, affine=aff)
        row["render"] = render_case(scene, cam, ["fvt", "cd"], [1, 2], 2 if quick else 5)
        res["real"].append(row)
        print(
            f"[scaling] {rv['name']}: scene x{row['prepare']['speedup_scene_vs_scipy']:.2f} vs scipy "
            f"({time.perf_counter() - t_start:.0f} s)",
            flush=True,
        )
    res["target4"] = target4(res)
    res["seconds"] = time.perf_counter() - t_start
    return res


def target4(res) -> dict:
    """Issue 10's targets 4 (prepare >= 5x scipy's cdt at 256^3 and 512^3 from C- and F-ordered
    input, chessboard_distance >= 3x with scipy's exact values) and 6 (a prepared uint8 scene is
    its padded grid, one byte per sample with a one-sample border, and the preparation's peak
    beyond the scene stays under one byte per voxel)."""
    out: dict = {"speedup": {}, "memory": {}}
    ok = True
    for row in res["synthetic"]:
        n = row["n"]
        pr = row["prepare"]
        if n in (256, 512):
            e = {
                "scene_C": pr["speedup_scene_vs_scipy"],
                "scene_F": pr["speedup_scene_fortran_vs_scipy"],
                "distance": pr["speedup_distance_vs_scipy"],
                "distance_equal_scipy": pr["distance_equal_scipy"],
            }
            e["pass"] = bool(
                min(e["scene_C"], e["scene_F"]) >= 5.0 and e["distance"] >= 3.0 and e["distance_equal_scipy"]
            )
            out["speedup"][n] = e
            ok &= e["pass"]
        m = row["memory"]["cdray_scene"]
        if "error" in m:
            continue
        padded = (n + 2) ** 3
        extra_beyond_scene = m["peak_extra"] - m["result_nbytes"]
        # The peak is judged from 256^3 on: below, fixed allocations of the process (about 0.7 MB)
        # are more than a byte per voxel; the scene's own size is judged at every size.
        mem_ok = (
            row["storage_dtype"] == "uint8"
            and row["scene_nbytes"] == padded
            and (extra_beyond_scene < row["voxels"] or n < 256)
        )
        out["memory"][n] = {
            "scene_nbytes": row["scene_nbytes"],
            "padded_samples": padded,
            "voxels": row["voxels"],
            "peak_extra": m["peak_extra"],
            "peak_extra_beyond_scene_per_voxel": extra_beyond_scene / row["voxels"],
            "resident_extra_per_voxel": m["resident_extra"] / row["voxels"],
            "peak_judged": n >= 256,
            "pass": bool(mem_ok),
        }
        ok &= mem_ok
    out["measured_sizes"] = sorted(out["speedup"])
    out["pass"] = bool(ok and 512 in out["speedup"] and 256 in out["speedup"])
    if 512 not in out["speedup"]:
        out["note"] = "512^3 not run (--quick): the speed target is judged by --full"
    return out


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------
def report(out: dict, name: str) -> None:
    p = plt()
    syn = out["synthetic"]
    fig, ax = p.subplots(1, 3, figsize=(16, 4.6))
    ns = [r["n"] for r in syn]
    for key, lab in (
        ("cdray_scene", "cdray.Scene (encode + DT)"),
        ("cdray_distance", "cdray.chessboard_distance"),
        ("scipy_cdt_from_labels", "scipy cdt (from labels)"),
        ("scipy_cdt", "scipy cdt (mask given)"),
    ):
        ax[0].plot(ns, [r["prepare"]["cpu"][key] for r in syn], marker="o", label=lab)
    ax[0].set(xscale="log", yscale="log", xlabel="n (volume n^3)", ylabel="seconds, 1 thread", title="prepare time")
    ax[0].set_xticks(ns, [str(n) for n in ns])
    for key, lab in (
        ("cdray_scene", "cdray.Scene"),
        ("cdray_distance", "cdray.chessboard_distance"),
        ("scipy_cdt", "scipy cdt"),
    ):
        ax[1].plot(ns, [r["memory"][key].get("peak_extra", np.nan) / r["voxels"] for r in syn], marker="o", label=lab)
    ax[1].axhline(1.0, color="gray", ls=":", lw=1)
    ax[1].set(
        xscale="log", xlabel="n", ylabel="peak RSS above baseline, bytes / voxel", title="peak memory (uint8 labels)"
    )
    ax[1].set_xticks(ns, [str(n) for n in ns])
    for a, ls in (("fvt", "--"), ("cd", "-")):
        for t in (1, 2):
            ax[2].plot(
                ns, [1e3 * r["render"][f"{a}|{t}"]["seconds"] for r in syn], ls, marker="o", label=f"{a}, {t} thread(s)"
            )
    ax[2].set(xscale="log", yscale="log", xlabel="n", ylabel="ms per 512^2 frame", title="render time (N=4 phantom)")
    ax[2].set_xticks(ns, [str(n) for n in ns])
    for a_ in ax:
        a_.grid(alpha=0.3)
        a_.legend(fontsize=8)
    fig.suptitle("cdray scaling" + (" [quick]" if out["quick"] else ""))
    fig.tight_layout()
    fig.savefig(RESULTS / f"{name}.png", dpi=100)
    p.close(fig)

    L = [
        f"# Scaling and cost{' [quick]' if out['quick'] else ''}",
        "",
        f"`{out['env']['command']}`. Phantom: the study's N = 4 sphere phantom scaled to n^3 (64 spheres). "
        f"Times are medians of interleaved repeats: CPU time of the calling thread for everything single-threaded "
        f"(prepare, scipy, 1-thread renders: the calling thread does all the work), wall time for 2-thread renders. "
        f"Run took {out['seconds']:.0f} s.",
        "",
        env_md(out["env"]),
        "",
        "## Prepare vs scipy (one thread)",
        "",
    ]
    hdr = [
        "volume",
        "voxels",
        "order",
        "Scene ms",
        "chessboard_distance ms",
        "scipy cdt ms (from labels)",
        "scipy cdt ms (mask)",
        "Scene speedup",
        "DT speedup",
        "Scene ms, x-fastest copy",
        "its speedup",
        "DT == scipy",
    ]
    body = []
    for r in syn + [x for x in out["real"] if "prepare" in x]:
        pr = dict(r["prepare"]["cpu"])
        pr.update(
            {
                k: v
                for k, v in r["prepare"].items()
                if k.startswith("speedup") or k in ("distance_equal_scipy", "source_order")
            }
        )
        nm = (
            f"{r['n']}^3 phantom"
            if "n" in r
            else f"{r['name']} {r['kind']}" + (f" (>= {r['threshold']:.6g})" if r.get("threshold") is not None else "")
        )
        body.append(
            [
                nm,
                r["voxels"],
                pr["source_order"],
                fmt(1e3 * pr["cdray_scene"]),
                fmt(1e3 * pr["cdray_distance"]),
                fmt(1e3 * pr["scipy_cdt_from_labels"]),
                fmt(1e3 * pr["scipy_cdt"]),
                fmt(pr["speedup_scene_vs_scipy"]),
                fmt(pr["speedup_distance_vs_scipy"]),
                fmt(1e3 * pr["cdray_scene_fortran_order"]),
                fmt(pr["speedup_scene_fortran_vs_scipy"]),
                pr["distance_equal_scipy"],
            ]
        )
    L += [md_table(hdr, body), ""]
    L += ["## Peak memory (fresh subprocess per case; VmHWM - VmRSS baseline with the array loaded)", ""]
    hdr = [
        "volume",
        "array bytes",
        "scene.nbytes",
        "storage",
        "Scene peak extra B/voxel",
        "Scene resident B/voxel",
        "chessboard_distance peak B/voxel",
        "scipy cdt peak B/voxel",
    ]
    body = []
    for r in syn + [x for x in out["real"] if "memory" in x]:
        m = r["memory"]
        nm = f"{r['n']}^3 phantom" if "n" in r else r["name"]
        g = lambda k, f, m=m, r=r: fmt(m[k][f] / r["voxels"]) if k in m and f in m[k] else "-"  # noqa: E731 (a table-cell shorthand)
        body.append(
            [
                nm,
                r["label_bytes"],
                r["scene_nbytes"],
                r["storage_dtype"],
                g("cdray_scene", "peak_extra"),
                g("cdray_scene", "resident_extra"),
                g("cdray_distance", "peak_extra"),
                g("scipy_cdt", "peak_extra"),
            ]
        )
    L += [md_table(hdr, body), ""]
    L += [
        "## Render, 512 x 512 orthographic (view 1 of the study), default skips, all default outputs",
        "",
        "'process CPU / wall' is how many cores' worth the process got during one such render: on this shared "
        "machine a 2-thread render gets about one core, so the 2-thread speedup measures the machine's load, not "
        "cdray's scaling.",
        "",
    ]
    hdr = [
        "volume",
        "algo",
        "threads",
        "ms",
        "pixel rays/s/thread (M)",
        "cast rays/s/thread (M)",
        "rays cast",
        "culled",
        "skipped (coherence)",
        "steps (M)",
        "2-thread speedup (wall)",
        "process CPU / wall",
    ]
    body = []
    for r in syn + [x for x in out["real"] if "render" in x]:
        nm = f"{r['n']}^3 phantom" if "n" in r else r["name"]
        for a in ("fvt", "cd"):
            for t in (1, 2):
                e = r["render"][f"{a}|{t}"]
                sp = r["render"][f"{a}|1"]["wall_seconds"] / e["wall_seconds"] if t == 2 else None
                body.append(
                    [
                        nm,
                        a,
                        t,
                        fmt(1e3 * e["seconds"]),
                        fmt(e["pixel_rays_per_s_per_thread"] / 1e6),
                        fmt(e["cast_rays_per_s_per_thread"] / 1e6),
                        e["rays_cast"],
                        e["rays_culled"],
                        e["rays_skipped"],
                        fmt(e["steps"] / 1e6),
                        fmt(sp) if sp else "-",
                        fmt(e.get("process_cpu_per_wall")),
                    ]
                )
    L += [md_table(hdr, body), ""]
    L += ["## Image size (128^3 N=4 phantom, cd)", ""]
    hdr = ["image", "threads", "ms", "pixel rays/s/thread (M)", "ms per Mpixel"]
    body = []
    for r in out["image_sizes"]:
        for t in (1, 2):
            e = r[f"cd|{t}"]
            body.append(
                [
                    f"{r['pixels_side']}^2",
                    t,
                    fmt(1e3 * e["seconds"]),
                    fmt(e["pixel_rays_per_s_per_thread"] / 1e6),
                    fmt(1e3 * e["seconds"] / (e["pixels"] / 1e6)),
                ]
            )
    L += [md_table(hdr, body), ""]
    L += ["## Skip features (128^3, 512^2 orthographic, 1 thread, outputs depth + normal)", ""]
    hdr = [
        "phantom",
        "algo",
        "setting",
        "ms",
        "x vs both off",
        "rays cast",
        "culled by box %",
        "skipped by coherence %",
        "steps (M)",
        "same depth",
    ]
    body = []
    for s in out["skips"]:
        for a in ("fvt", "cd"):
            off = s[f"{a}|both off"]["seconds"]
            for setting in ("all on", "no coherence", "no clip", "both off"):
                e = s[f"{a}|{setting}"]
                body.append(
                    [
                        s["phantom"],
                        a,
                        setting,
                        fmt(1e3 * e["seconds"]),
                        fmt(off / e["seconds"]),
                        e["rays_cast"],
                        fmt(100 * e["rays_culled"] / e["pixels"]),
                        fmt(100 * e["rays_skipped"] / e["pixels"]),
                        fmt(e["steps"] / 1e6),
                        e["identical_depth"],
                    ]
                )
            body.append(
                [
                    s["phantom"],
                    a,
                    "all 5 outputs vs depth only",
                    f"{fmt(1e3 * s[f'{a}|all outputs']['seconds'])} vs {fmt(1e3 * s[f'{a}|depth only']['seconds'])}",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                    "-",
                ]
            )
    L += [md_table(hdr, body), ""]
    t4 = out["target4"]
    sp = "; ".join(
        f"{n}^3: scene x{fmt(v['scene_C'])} (C order), x{fmt(v['scene_F'])} (F order), chessboard_distance "
        f"x{fmt(v['distance'])}{'' if v['distance_equal_scipy'] else ' (values DIFFER from scipy)'}"
        for n, v in t4["speedup"].items()
    )
    mem = ", ".join(
        f"{n}^3: nbytes {v['scene_nbytes']} = padded samples {v['padded_samples']}, peak beyond the scene "
        f"{v['peak_extra_beyond_scene_per_voxel']:.3f} B/voxel"
        for n, v in t4["memory"].items()
    )
    L += [
        f"**Targets 4 and 6** (prepare >= 5x scipy cdt at 256^3 and 512^3 from C and F order, chessboard_distance "
        f">= 3x with scipy's values, one thread; a uint8 scene is its padded grid, 1 byte per sample): {sp}; "
        f"memory {mem}: **{'PASS' if t4['pass'] else 'FAIL'}**" + (f" ({t4['note']})" if "note" in t4 else ""),
        "",
    ]
    write_md(name, "\n".join(L))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true")
    g.add_argument("--full", action="store_true")
    g.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--report-only", action="store_true", help="redo the table and plot from the JSON")
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return
    name = "scaling" + ("_quick" if args.quick else "")
    if args.report_only:
        out = json.loads((RESULTS / f"{name}.json").read_text())
        out["target4"] = target4(out)  # the judging as it is now, from the measured rows
        write_json(name, out)
    else:
        out = run(quick=args.quick)
        write_json(name, out)
    report(out, name)
    print(open(RESULTS / f"{name}.md").read())


if __name__ == "__main__":
    main()

"""Render a .blend's active camera through the cdray add-on, from the command line.

    python -m addon.cli blend_samples/spheres.blend --out out/spheres.png [--save-blend out/spheres.blend]
        [--camera NAME] [--volume NAME] [--mode trilinear_center] [--algorithm cd] [--samples 2]
        [--percentage 100] [--addon source|installed]
    python -m addon.cli FILE.blend --frames 1-48 --out out/frame_####.png [--render cast|engine|scene]

With ``--frames`` (``1-48``, ``1..10,20``) ``--out`` is a pattern: ``#`` runs become the frame
number, padded as Blender pads it (no ``#``: four digits appended). ``--render cast`` (default)
casts the camera at each frame and writes the shaded image (``api.cast_frames``); ``engine``
renders the frames with the CDRAY engine through Blender's render pipeline, ``scene`` with the
scene's own engine (e.g. Cycles) and *Update on Frame Change* on (``api.render_frames``; the
scene's colour management applies, as for any render). The time per frame is printed.

(from the repository root, with a Python that has the ``bpy`` module and ``cdray``). It opens the
.blend in bpy, enables the add-on (``source``: this checkout's ``addon/`` through a temporary local
extension repository, the default; ``installed``: the extension installed in Blender's user
repositories), casts with ``api.cast_camera`` (the code path of the *Cast from Camera* button),
writes the shaded image as an sRGB PNG and, with ``--save-blend``, saves a copy of the file with
the point cloud and the cast's images packed in. Progress goes to stdout; exit status 0 on
success, 2 on a bad argument or scene, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ADDON_DIR = Path(__file__).resolve().parent
CLI_REPO = "cdray_cli"
#: The one folder cdray writes to besides the outputs asked for: here the command line's temporary
#: extension repository (a link to addon/, removed at exit). Default: the system's temp folder.
CACHE_ENV = "CDRAY_CACHE_DIR"


def _say(line: str) -> None:
    print(f"[cdray] {line}", flush=True)


def enable_source_addon(bpy):
    """Enable ``addon/`` of this checkout as the extension ``bl_ext.cdray_cli.cdray``; returns
    (module, cleanup)."""
    module = f"bl_ext.{CLI_REPO}.cdray"
    repo_dir = Path(tempfile.mkdtemp(prefix="cdray-cli-repo-", dir=os.environ.get(CACHE_ENV) or None))
    try:
        (repo_dir / "cdray").symlink_to(ADDON_DIR, target_is_directory=True)
    except OSError:  # no symlinks here: a copy does as well
        shutil.copytree(ADDON_DIR, repo_dir / "cdray", ignore=shutil.ignore_patterns("__pycache__", "wheels"))
    repos = bpy.context.preferences.extensions.repos
    repo = repos.new(name="cdray cli", module=CLI_REPO, custom_directory=str(repo_dir), source="USER")
    if bpy.ops.preferences.addon_enable(module=module) != {"FINISHED"}:
        raise RuntimeError(f"could not enable the add-on from {ADDON_DIR}")

    def cleanup():
        repos.remove(repo)  # disables the add-on it holds
        shutil.rmtree(repo_dir, ignore_errors=True)

    return sys.modules[module], cleanup


def enable_installed_addon(bpy):
    """Enable the cdray extension installed in Blender's repositories; returns (module, cleanup)."""
    import addon_utils

    names = [
        m.__name__
        for m in addon_utils.modules()
        if m.__name__.startswith("bl_ext.") and m.__name__.rsplit(".", 1)[-1] == "cdray"
    ]
    if not names:
        raise RuntimeError("no installed cdray extension found (install the zip, or use --addon source)")
    name = names[0]
    if name not in bpy.context.preferences.addons and bpy.ops.preferences.addon_enable(module=name) != {"FINISHED"}:
        raise RuntimeError(f"could not enable {name}")
    return sys.modules[name], lambda: None


def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="python -m addon.cli", description=__doc__.split("\n\n")[0])
    ap.add_argument("blend", help=".blend file with a camera and cdray volumes")
    ap.add_argument(
        "--out",
        required=True,
        help="PNG to write (the shaded image, sRGB, transparent background); with --frames a pattern, # = frame",
    )
    ap.add_argument("--frames", help="frames to render, e.g. 1-48 or 1..10,20 (default: the current frame, once)")
    ap.add_argument(
        "--render",
        choices=("cast", "engine", "scene"),
        default="cast",
        help="with --frames: cast per frame (default), the CDRAY engine, or the scene's engine with "
        "Update on Frame Change",
    )
    ap.add_argument("--save-blend", help="also save a copy of the .blend with the point cloud and images")
    ap.add_argument("--camera", help="camera object to cast from (default: the scene's active camera)")
    ap.add_argument(
        "--volume",
        action="append",
        help="volume object to cast (repeatable; default: the scene's cast setting, normally every visible volume)",
    )
    ap.add_argument("--mode", help="zero_order, trilinear_center, trilinear_vertex or smooth (default: the scene's)")
    ap.add_argument("--algorithm", help="cd, cd_tabulated, cd_scaled, fvt or octree (default: the scene's)")
    ap.add_argument("--samples", type=int, help="n x n rays per pixel for the shaded image (default: the scene's)")
    ap.add_argument("--percentage", type=int, help="render resolution percentage (default: the scene's)")
    ap.add_argument(
        "--addon",
        choices=("source", "installed"),
        default="source",
        help="the add-on of this checkout (default) or the installed extension",
    )
    return ap.parse_args(argv)


#: What a cast or render raises for a problem of the data or the output (the readers' and the core's
#: errors, a file that cannot be written, too little memory, a render that failed): said, exit 1.
RUN_ERRORS = (ValueError, OSError, MemoryError, RuntimeError)
#: ``RenderSettings.resolution_percentage``'s range (Blender clamps other values silently).
PERCENTAGE_RANGE = (1, 32767)


def _set_cast_settings(mod, scene, args) -> None:
    """--mode, --algorithm and --samples into the scene's cast settings (what the engine and the
    frame-change handlers use), checked as a cast checks them (``CastError``)."""
    import cdray

    s = scene.cdray_cast
    for name, names, what in (("mode", cdray.MODES, "surface mode"), ("algorithm", cdray.ALGORITHMS, "algorithm")):
        value = getattr(args, name)
        if value is not None:
            setattr(s, name, mod.camera_render.cdray_name(value, names, what).upper())
    if args.samples is not None:
        s.samples = mod.camera_render.checked_samples(args.samples)


def _frames(mod, args, scene, camera, vols) -> int:
    """The --frames run: every frame cast or rendered, the time per frame printed."""
    try:
        frames = mod.api.parse_frames(args.frames)
    except ValueError as exc:
        print(f"[cdray] error: --frames: {exc}", file=sys.stderr)
        return 2
    if camera is not None:
        scene.camera = camera
    out = os.path.abspath(args.out)
    t0 = time.perf_counter()
    try:
        if args.render == "cast":
            written = mod.api.cast_frames(
                frames, out, scene, volume=vols, mode=args.mode, algorithm=args.algorithm, samples=args.samples
            )
        else:
            if vols is not None:
                raise mod.api.CastError(
                    f"--volume casts with --render cast only; --render {args.render} renders "
                    "the volumes enabled for rendering"
                )
            _set_cast_settings(mod, scene, args)
            engine = "CDRAY" if args.render == "engine" else None
            written = mod.api.render_frames(frames, out, scene, engine=engine, update_on_frame_change=engine is None)
    except mod.api.CastError as exc:
        print(f"[cdray] error: {exc}", file=sys.stderr)
        return 2
    except RUN_ERRORS as exc:
        print(f"[cdray] error: {exc}", file=sys.stderr)
        return 1
    seconds = time.perf_counter() - t0
    r = scene.render
    _say(
        f"wrote {len(written)} frames ({written[0]} .. {written[-1]}), {args.render}, "
        f"{r.resolution_x * r.resolution_percentage // 100} x {r.resolution_y * r.resolution_percentage // 100} px: "
        f"{seconds:.2f} s, {seconds / len(written):.3f} s per frame"
    )
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    blend = Path(args.blend)
    if not blend.is_file():
        print(f"[cdray] error: no such .blend file: {blend}", file=sys.stderr)
        return 2
    if args.frames is not None and args.save_blend:
        print("[cdray] error: --save-blend saves a single cast: leave out --frames", file=sys.stderr)
        return 2
    if args.percentage is not None and not PERCENTAGE_RANGE[0] <= args.percentage <= PERCENTAGE_RANGE[1]:
        print(
            f"[cdray] error: --percentage must be in {PERCENTAGE_RANGE[0]} .. {PERCENTAGE_RANGE[1]}, not "
            f"{args.percentage}",
            file=sys.stderr,
        )
        return 2
    import bpy

    mod, cleanup = (enable_source_addon if args.addon == "source" else enable_installed_addon)(bpy)
    try:
        _say(f"add-on {mod.__name__} ({os.path.dirname(mod.__file__)}), Blender {bpy.app.version_string}")
        try:
            opened = bpy.ops.wm.open_mainfile(filepath=str(blend.resolve()))
        except RuntimeError as exc:  # (not a .blend, a damaged one)
            opened = str(exc).removeprefix("Error: ").strip()
        if opened != {"FINISHED"}:
            print(f"[cdray] error: could not open {blend}: {opened}", file=sys.stderr)
            return 2
        scene = bpy.context.scene
        camera = None
        if args.camera:
            camera = bpy.data.objects.get(args.camera)
            if camera is None:
                print(f"[cdray] error: no object named {args.camera!r}", file=sys.stderr)
                return 2
        vols = None
        if args.volume:
            missing = [v for v in args.volume if v not in bpy.data.objects]
            if missing:
                print(f"[cdray] error: no object named {', '.join(missing)}", file=sys.stderr)
                return 2
            vols = [bpy.data.objects[v] for v in args.volume]
        if args.percentage is not None:
            scene.render.resolution_percentage = args.percentage
        if args.frames is not None:
            return _frames(mod, args, scene, camera, vols)
        outputs = ("image", "points") if args.save_blend else ("image",)
        try:
            res = mod.api.cast_camera(
                scene,
                camera,
                vols,
                mode=args.mode,
                algorithm=args.algorithm,
                samples=args.samples,
                outputs=outputs,
                log=_say,
            )
            png = res.write_png(args.out)
        except mod.api.CastError as exc:
            print(f"[cdray] error: {exc}", file=sys.stderr)
            return 2
        except RUN_ERRORS as exc:
            print(f"[cdray] error: {exc}", file=sys.stderr)
            return 1
        r = res.render
        hits = int((r.label != 0).sum())
        _say(
            f"wrote {png}: {r.width} x {r.height} px, {hits:,} surface pixels, labels "
            f"{sorted(int(v) for v in set(r.label[r.label != 0].tolist()))}"
        )
        if args.save_blend:
            out = Path(args.save_blend).resolve()
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
                mod.output.pack_images(res.images.values())
                bpy.ops.wm.save_as_mainfile(filepath=str(out), compress=True)
            except RUN_ERRORS as exc:
                print(f"[cdray] error: --save-blend {out}: {exc}", file=sys.stderr)
                return 1
            _say(
                f"wrote {out} (point cloud {res.points.name!r}: {len(res.points.data.points):,} points; "
                f"images {', '.join(sorted(i.name for i in res.images.values()))})"
            )
        return 0
    finally:
        cleanup()


if __name__ == "__main__":
    raise SystemExit(main())

"""The Python face of the prepared scene: input checks, label bookkeeping, hits as arrays."""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from . import _core
from ._core import Hits
from ._options import (
    ALGORITHMS,
    CAST_OUTPUTS,
    DEFAULT_OUTPUTS,
    GRAY_MODES,
    INT_MAX,
    MAX_LABEL,
    MAX_SAMPLES,
    MAX_VOXELS,
    MODES,
    OUTPUTS,
    SEED_MAX,
    integer,
    real,
    real_array,
)
from ._palette import palette
from ._results import RenderResult
from .io import check_affine


def _affine(affine, spacing, origin) -> np.ndarray:
    if affine is not None and (spacing is not None or origin is not None):
        raise ValueError("give either affine or spacing/origin, not both")
    if affine is not None:
        return check_affine(real_array(affine, "affine"))
    a = np.eye(4)
    if spacing is not None:
        s = real_array(spacing, "spacing")
        if s.shape not in ((), (3,)):
            raise ValueError(f"spacing must be 3 numbers (sx, sy, sz) or one for all axes, got shape {s.shape}")
        if not np.all(np.isfinite(s)) or np.any(s == 0):
            raise ValueError(f"spacing must be finite and nonzero, got {s.tolist()}")
        a[[0, 1, 2], [0, 1, 2]] = s
    if origin is not None:
        o = real_array(origin, "origin")
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ValueError(f"origin must be 3 finite numbers, got {origin!r}")
        a[:3, 3] = o
    return check_affine(a)


#: Scene.render's float32 buffers hold world values: the scene's box (and a hit's depth) must be
#: within float32's finite range, and its smallest voxel edge at least this, so that detail of
#: float32's relative precision (1e-7) of a voxel is still a normal float32 (>= 1.2e-38).
RENDER_MIN_VOXEL = 1e-30
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def _native(volume: np.ndarray) -> np.ndarray:
    """The array in native byte order (byte-swapped input is converted once)."""
    if not volume.dtype.isnative:
        return volume.astype(volume.dtype.newbyteorder("="))
    return volume


class Scene:
    """A label or gray-level volume prepared for chessboard-distance ray casting.

    ``Scene(volume, mode="zero_order", threshold=None, labels=None, affine=None, spacing=None,
    origin=None)``: ``volume`` is a 3-D array indexed ``[x, y, z]``; integer labels (0 is
    background) unless ``threshold`` is given, then gray levels of any integer or float dtype with
    the object where the interpolated value reaches the threshold. See docs/api.md.
    """

    def __init__(
        self,
        volume,
        *,
        mode: str = "zero_order",
        threshold: float | None = None,
        labels: Iterable[int] | None = None,
        affine=None,
        spacing=None,
        origin=None,
    ):
        if isinstance(volume, np.ma.MaskedArray):
            raise TypeError(
                "volume is a masked array, whose mask the scene would ignore: fill it first, e.g. "
                "volume.filled(0) for labels (0 = background) or volume.filled(np.nan) for gray levels"
            )
        if not isinstance(volume, np.ndarray):
            volume = np.asarray(volume)
        if volume.ndim != 3:
            raise ValueError(f"volume must be 3-D [x, y, z], got shape {volume.shape}")
        if 0 in volume.shape:
            raise ValueError(f"volume has an empty axis: shape {volume.shape}")
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {MODES}")
        kind = volume.dtype.kind
        if threshold is None:
            if kind == "b":
                volume = volume.view(np.uint8)
            elif kind not in "iu":
                raise TypeError(
                    f"a label volume needs an integer dtype, got {volume.dtype}; "
                    "pass threshold= for a gray-level volume"
                )
        else:
            if labels is not None:
                raise ValueError("labels= applies to label volumes, not to a gray-level volume with threshold=")
            if mode not in GRAY_MODES:
                raise ValueError(
                    "mode='smooth' reconstructs a smooth surface from labels; a gray-level volume (threshold=) "
                    "has its own smooth interpolant: use mode='trilinear_vertex' or 'trilinear_center', or pass "
                    "the thresholded volume as labels, e.g. (volume >= threshold).astype(np.uint8)"
                )
            if kind == "b":
                volume = volume.view(np.uint8)
            elif volume.dtype == np.float16:  # exactly representable; the core reads float32/64
                volume = volume.astype(np.float32)
            elif kind not in "iuf" or volume.dtype.itemsize > 8:
                raise TypeError(f"unsupported gray-level dtype {volume.dtype}")
            threshold = real(threshold, "threshold")
        self._source = _native(volume)
        self._affine = _affine(affine, spacing, origin)
        self._mode = mode
        self._threshold = threshold
        self._label_counts: dict[int, int] | None = None
        if threshold is None:
            values, counts = _core.label_stats(self._source)
            if values[0] < 0:
                raise ValueError(f"negative label {int(values[0])} in the volume; labels must be in 0 .. {MAX_LABEL}")
            if values[-1] > MAX_LABEL:
                raise ValueError(f"label {int(values[-1])} is beyond the encodable range 0 .. {MAX_LABEL}")
            self._label_counts = {int(v): int(c) for v, c in zip(values, counts, strict=True) if v != 0}
        self._core: _core.Scene
        self._visible: tuple[int, ...] = ()
        self.prepare_seconds = 0.0
        self._prepare(labels)

    def _prepare(self, labels) -> None:
        start = time.perf_counter()
        if self._threshold is None:
            assert self._label_counts is not None
            if labels is None:
                visible = sorted(self._label_counts)
            else:
                visible = sorted({integer(v, "labels", 1, MAX_LABEL) for v in labels})
            self._core = _core.Scene.from_labels(self._source, visible, self._mode, self._affine)
            self._visible = tuple(visible)
        else:
            self._core = _core.Scene.from_gray(self._source, self._threshold, self._mode, self._affine)
            self._visible = (1,)
        self.prepare_seconds = time.perf_counter() - start

    def set_labels(self, labels: Iterable[int] | None) -> None:
        """Show only these labels (None: all); re-prepares from the source array."""
        if self._threshold is not None:
            raise ValueError("set_labels applies to label volumes, not to a gray-level volume")
        self._prepare(labels)

    # --- what the scene is -------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self._source.shape)  # type: ignore[return-value]

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def kind(self) -> str:
        return "gray" if self._threshold is not None else "labels"

    @property
    def threshold(self) -> float | None:
        return self._threshold

    @property
    def affine(self) -> np.ndarray:
        return self._affine.copy()

    @property
    def labels(self) -> tuple[int, ...]:
        """The visible labels (gray-level scenes: (1,))."""
        return self._visible

    @property
    def label_counts(self) -> dict[int, int]:
        """Voxels per nonzero label in the source (label volumes only)."""
        return dict(self._label_counts or {})

    @property
    def storage_dtype(self) -> np.dtype:
        return np.dtype(f"uint{self._core.storage_bits}")

    @property
    def nbytes(self) -> int:
        """Bytes of the prepared grid (the one encoded array; mode "smooth": and its band)."""
        return int(self._core.nbytes)

    @property
    def core(self) -> _core.Scene:
        return self._core

    # --- casting ---------------------------------------------------------------------------------
    def cast(
        self,
        origins,
        directions,
        algorithm: str = "cd",
        t_min=0.0,
        t_max=np.inf,
        threads: int | None = None,
        *,
        clip_to_objects: bool = True,
        traverse: bool = True,
        outputs=CAST_OUTPUTS,
    ) -> Hits:
        """Cast world-space rays ``origin + t * direction``; see docs/api.md for every field.

        ``outputs``: the fields of the returned `Hits` to compute (some of ``CAST_OUTPUTS``); the
        others are None and cost nothing (position, normal and traversed take work of their own).
        ``clip_to_objects=False`` traverses from the array's boundary instead of the 1-cells'
        bounds (same answers); ``traverse=False`` stops every ray before its traversal (all
        misses), which benchmarks subtract to get pure traversal time, as the paper does.
        """
        if algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {ALGORITHMS}")
        origins = _float_rays(origins, "origins")
        directions = _float_rays(directions, "directions")
        t_min, t_max = _bound(t_min, "t_min"), _bound(t_max, "t_max")
        n_threads = _threads(threads)
        wanted = _outputs(outputs, CAST_OUTPUTS, "cast")
        return self._core.cast(
            origins,
            directions,
            algorithm,
            t_min,
            t_max,
            n_threads,
            bool(clip_to_objects),
            bool(traverse),
            list(wanted),
        )

    def render(
        self,
        camera: _core.Camera,
        algorithm: str = "cd",
        outputs=DEFAULT_OUTPUTS,
        threads: int | None = None,
        progress=None,
        *,
        samples: int = 1,
        jitter: bool = True,
        seed: int = 0,
        colors=None,
        ambient: float = 0.15,
        clip_to_objects: bool = True,
        coherence: bool = True,
        progress_interval: float = 0.1,
    ) -> RenderResult:
        """Render from a `cdray.Camera`: one ray per pixel centre (plus samples x samples
        stratified rays per pixel for `shaded` when samples > 1).

        ``progress(done, total)`` is called from this thread about every ``progress_interval``
        seconds and may return False (or raise) to cancel: then `cdray.Cancelled` (or the
        exception) is raised and no buffers are returned. The scene itself is never modified,
        so renders may run concurrently. A scene whose world values do not fit the float32
        buffers is refused (see ``_check_float32``; use cast(), in float64).
        """
        if not isinstance(camera, _core.Camera):
            raise TypeError(f"camera must be a cdray.Camera, got {type(camera).__name__}")
        if algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {ALGORITHMS}")
        outputs = _outputs(outputs, OUTPUTS, "render")
        n_threads = _threads(threads)
        samples = integer(samples, "samples", 1, MAX_SAMPLES)
        seed = integer(seed, "seed", 0, SEED_MAX)
        ambient = real(ambient, "ambient", 0.0, 1.0)
        if progress is not None and not callable(progress):
            raise TypeError("progress must be callable(done, total) or None")
        self._check_float32(camera)
        cols = palette(self._visible, colors)
        lut = sorted(cols)
        flat = [float(v) for l in lut for v in cols[l]]
        raw = self._core.render(
            camera,
            algorithm,
            list(outputs),
            n_threads,
            progress,
            samples,
            bool(jitter),
            seed,
            bool(clip_to_objects),
            bool(coherence),
            lut,
            flat,
            ambient,
            float(progress_interval),
            32,
        )
        raw.stats.prepare_seconds = self.prepare_seconds
        return RenderResult(
            width=camera.width,
            height=camera.height,
            colors=cols,
            stats=raw.stats,
            shaded=raw.shaded,
            depth=raw.depth,
            position=raw.position,
            normal=raw.normal,
            label=raw.label,
            steps=raw.steps,
        )

    def _check_float32(self, camera: _core.Camera) -> None:
        """A ValueError when this scene's world values do not fit Scene.render's float32 buffers
        (see RENDER_MIN_VOXEL): every hit lies in the box of index coordinates -1.5 .. n + 0.5 (the
        widest any mode's cells reach) and its depth is at most its distance to the camera."""
        a = self._affine
        edge = float(np.hypot.reduce(a[:3, :3], axis=0).min())
        if edge < RENDER_MIN_VOXEL:
            raise ValueError(
                f"Scene.render: the smallest voxel edge is {edge:g}, below {RENDER_MIN_VOXEL:g}: the float32 "
                "render buffers would lose the scene's detail to underflow; use Scene.cast (float64) or "
                "rescale the affine (other units)"
            )
        box = np.array(
            [
                (x, y, z)
                for x in (-1.5, self.shape[0] + 0.5)
                for y in (-1.5, self.shape[1] + 0.5)
                for z in (-1.5, self.shape[2] + 0.5)
            ]
        )
        world = box @ a[:3, :3].T + a[:3, 3]
        reach = float(np.abs(world).max())
        depth = min(float(np.hypot.reduce(world - camera.position, axis=1).max()), camera.clip_end)
        if not max(reach, depth) <= _FLOAT32_MAX:
            raise ValueError(
                f"Scene.render: world coordinates up to {reach:g} and depths up to {depth:g} do not fit the "
                f"float32 render buffers (largest {_FLOAT32_MAX:g}); use Scene.cast (float64) or rescale the "
                "affine (other units)"
            )

    def __repr__(self) -> str:
        return (
            f"cdray.Scene(shape={self.shape}, mode={self.mode!r}, kind={self.kind!r}, "
            f"labels={len(self._visible)}, storage={self.storage_dtype})"
        )


def _outputs(outputs, known: tuple[str, ...], what: str) -> tuple[str, ...]:
    """A name or names of outputs, each one of ``known``."""
    names = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    bad = [o for o in names if o not in known]
    if bad:
        raise ValueError(f"unknown {what} outputs {bad}; expected some of {known}")
    return names


def _threads(threads) -> int:
    """The core's thread count: None means all cores (the core's 0)."""
    return 0 if threads is None else integer(threads, "threads (None: all cores)", 1, INT_MAX)


def _bound(v, what: str):
    """A scalar or (N,) array of real numbers (not strings or objects)."""
    if isinstance(v, (bool, np.bool_)) or isinstance(v, (str, bytes)):
        raise TypeError(f"{what} must be a number or an array of numbers, got {v!r}")
    arr = np.asarray(v)
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"{what} must be a number or an array of numbers, got dtype {arr.dtype}")
    return float(arr) if arr.ndim == 0 else arr


def _float_rays(a, what: str) -> np.ndarray:
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"{what} must be a float array of shape (N, 3), got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{what} must have shape (N, 3), got {np.shape(a)}")
    return arr


def chessboard_distance(mask, max_distance: int | None = None, dtype="int32") -> np.ndarray:
    """Chessboard distance of every False voxel to the nearest True voxel (0 on True voxels).

    Clamped at ``max_distance`` when given. Without any True voxel every value is
    ``max_distance``, or -1 without one (as scipy returns). ``dtype``: int32 (scipy's type), or
    uint16 / uint8 when the distances fit (a ValueError says when they do not). The result has
    the mask's memory order (C or F); a bool or uint8 mask in either order is read without a copy.
    """
    m = np.asarray(mask)
    if m.ndim != 3:
        raise ValueError(f"mask must be 3-D, got shape {m.shape}")
    if max_distance is not None:
        max_distance = integer(max_distance, "max_distance", 0, 2**63 - 1)
    dt = np.dtype(dtype)
    if dt not in (np.dtype(np.int32), np.dtype(np.uint16), np.dtype(np.uint8)):
        raise ValueError(f"dtype must be int32, uint16 or uint8, got {dt}")
    if m.size == 0:
        return np.zeros(m.shape, dtype=dt)
    if m.size > MAX_VOXELS:
        raise ValueError(f"mask has {m.size} voxels, more than cdray supports ({MAX_VOXELS})")
    if m.dtype != np.bool_ and m.dtype != np.uint8:
        m = m != 0  # keeps a C or F order (numpy's order="K")
    if not (m.flags.c_contiguous or m.flags.f_contiguous):
        m = np.ascontiguousarray(m)
    if max_distance is not None and max_distance > np.iinfo(dt).max:
        # Only a mask without True voxels has max_distance itself as a value; any other mask's
        # distances stop at the largest dimension - 1, so that clamp gives the same result.
        if not m.any():
            raise ValueError(
                f"the mask has no True voxel, so every distance is max_distance = {max_distance}, which {dt} "
                f"cannot hold (largest {np.iinfo(dt).max}): pass a smaller max_distance"
            )
        max_distance = max(m.shape) - 1
    return _core.chessboard_distance(m, -1 if max_distance is None else max_distance, dt.name)

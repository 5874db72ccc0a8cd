"""
cdray core: chessboard-distance voxel traversal (Sramek 1994)
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['ALGORITHMS', 'CAST_OUTPUTS', 'Camera', 'Cancelled', 'DEFAULT_RENDER_OUTPUTS', 'Hits', 'MAX_LABEL', 'MAX_RESOLUTION', 'MAX_SAMPLES', 'MAX_VOXELS', 'MODES', 'RENDER_OUTPUTS', 'RenderBuffers', 'RenderStats', 'SMOOTH_SCALE', 'Scene', 'chessboard_distance', 'label_stats']
class Hits:
    """
    What Scene.cast returns: one entry per ray (None: output not asked for).
    """
    def __init__(self, hit: numpy.ndarray | None = None, t: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, normal: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, label: typing.Annotated[numpy.typing.ArrayLike, numpy.int32] | None = None, voxel: typing.Annotated[numpy.typing.ArrayLike, numpy.int64] | None = None, steps: typing.Annotated[numpy.typing.ArrayLike, numpy.uint32] | None = None, traversed: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None) -> None:
        """
        Hits(hit, t, position, normal, label, voxel, steps, traversed): each field None or one entry per
        ray, (N,) or, for position, normal and voxel, (N, 3); a ValueError names a field that differs.
        """
    def __len__(self) -> int:
        ...
    @property
    def hit(self) -> numpy.ndarray | None:
        """
        (N,) bool
        """
    @property
    def label(self) -> numpy.typing.NDArray[numpy.int32] | None:
        """
        (N,) int32, 0 on a miss
        """
    @property
    def normal(self) -> numpy.typing.NDArray[numpy.float64] | None:
        """
        (N, 3) float64 unit world normal out of the object, NaN on a miss
        """
    @property
    def position(self) -> numpy.typing.NDArray[numpy.float64] | None:
        """
        (N, 3) float64 world, NaN on a miss
        """
    @property
    def steps(self) -> numpy.typing.NDArray[numpy.uint32] | None:
        """
        (N,) uint32 cells the traversal examined
        """
    @property
    def t(self) -> numpy.typing.NDArray[numpy.float64] | None:
        """
        (N,) float64, inf on a miss; hit point = origin + t * direction
        """
    @property
    def traversed(self) -> numpy.typing.NDArray[numpy.float64] | None:
        """
        (N,) float64 index-space length the traversal covered
        """
    @property
    def voxel(self) -> numpy.typing.NDArray[numpy.int64] | None:
        """
        (N, 3) int64 cell holding the hit, -1 on a miss
        """
class RenderStats:
    """
    What a render did (see docs/api.md).
    """
    def __add__(self, arg0: RenderStats) -> RenderStats:
        ...
    def __init__(self) -> None:
        ...
    def __repr__(self) -> str:
        ...
    @property
    def coherence_block(self) -> int:
        ...
    @property
    def coherence_radius(self) -> int:
        ...
    @property
    def pixels(self) -> int:
        ...
    @property
    def prepare_seconds(self) -> float:
        ...
    @prepare_seconds.setter
    def prepare_seconds(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def rays_cast(self) -> int:
        """
        rays traversed (all samples)
        """
    @property
    def rays_culled(self) -> int:
        """
        of those, rays that missed the 1-cell box: no traversal
        """
    @property
    def rays_leapt(self) -> int:
        """
        cast rays that started at their block's certified depth
        """
    @property
    def rays_skipped(self) -> int:
        """
        rays certified as misses by ray coherence, never cast
        """
    @property
    def seconds(self) -> float:
        ...
    @property
    def steps(self) -> int:
        """
        traversal steps of all cast rays and witnesses
        """
    @property
    def witness_certified(self) -> int:
        ...
    @property
    def witness_rays(self) -> int:
        ...
class RenderBuffers:
    """
    What _core.Scene.render returns: the buffers asked for (None otherwise) and stats.
    """
    @property
    def depth(self) -> numpy.typing.NDArray[numpy.float32] | None:
        ...
    @property
    def label(self) -> numpy.typing.NDArray[numpy.int32] | None:
        ...
    @property
    def normal(self) -> numpy.typing.NDArray[numpy.float32] | None:
        ...
    @property
    def position(self) -> numpy.typing.NDArray[numpy.float32] | None:
        ...
    @property
    def shaded(self) -> numpy.typing.NDArray[numpy.float32] | None:
        ...
    @property
    def stats(self) -> RenderStats:
        ...
    @property
    def steps(self) -> numpy.typing.NDArray[numpy.uint32] | None:
        ...
class Cancelled(Exception):
    pass
class Scene:
    """
    A prepared voxel scene (use cdray.Scene, the Python face, instead).
    """
    @staticmethod
    def from_gray(volume: numpy.ndarray, threshold: typing.SupportsFloat | typing.SupportsIndex, mode: str, affine: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> Scene:
        ...
    @staticmethod
    def from_labels(volume: numpy.ndarray, visible: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], mode: str, affine: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> Scene:
        ...
    def band_lookup(self, points: typing.Annotated[numpy.typing.ArrayLike, numpy.int64]) -> numpy.typing.NDArray[numpy.int32]:
        """
        Stored value of each sample (N, 3) in -1 .. n; -65536 where it is not in the band.
        """
    def cast(self, origins: typing.Any, directions: typing.Any, algorithm: str = 'cd', t_min: typing.Any = 0.0, t_max: typing.Any = ..., threads: typing.SupportsInt | typing.SupportsIndex = 0, clip_to_objects: bool = True, traverse: bool = True, outputs: collections.abc.Sequence[str] = ['hit', 't', 'position', 'normal', 'label', 'voxel', 'steps', 'traversed']) -> Hits:
        """
        Cast world-space rays; returns Hits with the outputs asked for (the others None and not computed).
        traverse=False sets the rays up and stops before the traversal (for timing).
        """
    def render(self, camera: Camera, algorithm: str = 'cd', outputs: collections.abc.Sequence[str] = ['shaded', 'depth', 'position', 'normal', 'label'], threads: typing.SupportsInt | typing.SupportsIndex = 0, progress: typing.Any = None, samples: typing.SupportsInt | typing.SupportsIndex = 1, jitter: bool = True, seed: typing.SupportsInt | typing.SupportsIndex = 0, clip_to_objects: bool = True, coherence: bool = True, color_labels: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] = [], colors: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex] = [], ambient: typing.SupportsFloat | typing.SupportsIndex = 0.15000000596046448, interval: typing.SupportsFloat | typing.SupportsIndex = 0.1, tile: typing.SupportsInt | typing.SupportsIndex = 32) -> RenderBuffers:
        """
        Render from a camera; returns RenderBuffers (the buffers asked for, the others None) and its stats.
        Raises Cancelled when progress returned False.
        """
    @property
    def affine(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def background(self) -> float:
        ...
    @property
    def band_coords(self) -> numpy.typing.NDArray[numpy.int64]:
        """
        Samples (K, 3) of the smooth mode's band, index space (-1 .. n), in storage order.
        """
    @property
    def band_nbytes(self) -> int:
        """
        Bytes of the smooth mode's band (values and brick index), included in nbytes; 0 in other modes.
        """
    @property
    def band_values(self) -> numpy.typing.NDArray[numpy.int16]:
        """
        Stored values (K,) of the band samples (phi = value / SMOOTH_SCALE voxels), as band_coords.
        """
    @property
    def is_gray(self) -> bool:
        ...
    @property
    def mode(self) -> str:
        ...
    @property
    def nbytes(self) -> int:
        ...
    @property
    def object_bounds(self) -> typing.Any:
        ...
    @property
    def shape(self) -> tuple[int, int, int]:
        ...
    @property
    def storage_bits(self) -> int:
        ...
    @property
    def threshold(self) -> float:
        ...
class Camera:
    """
    Blender's camera model (perspective and orthographic), parameter for parameter.
    
    Pixel coordinates are continuous with (0, 0) at the bottom-left corner of the image; pixel
    (col, row) has its centre at (col + 0.5, row + 0.5) and row 0 is the bottom row. The camera looks
    down its local -Z with +Y up; matrix_world's axes are normalised as Blender does, so object scale
    does not change the view. Depth is view-space depth along the camera's -Z (Blender's Z pass).
    
    Rays start on the near clip plane and their direction has camera-space z == -1, so a point
    origin + t * direction has depth clip_start + t; t runs from 0 to t_max = clip_end - clip_start.
    """
    def __init__(self, matrix_world: typing.Any, *, type: str = 'PERSP', lens: typing.SupportsFloat | typing.SupportsIndex = 50.0, sensor_width: typing.SupportsFloat | typing.SupportsIndex = 36.0, sensor_height: typing.SupportsFloat | typing.SupportsIndex = 24.0, sensor_fit: str = 'AUTO', shift_x: typing.SupportsFloat | typing.SupportsIndex = 0.0, shift_y: typing.SupportsFloat | typing.SupportsIndex = 0.0, ortho_scale: typing.SupportsFloat | typing.SupportsIndex = 6.0, clip_start: typing.SupportsFloat | typing.SupportsIndex = 0.1, clip_end: typing.SupportsFloat | typing.SupportsIndex = 1000.0, width: typing.SupportsInt | typing.SupportsIndex = 1920, height: typing.SupportsInt | typing.SupportsIndex = 1080, pixel_aspect_x: typing.SupportsFloat | typing.SupportsIndex = 1.0, pixel_aspect_y: typing.SupportsFloat | typing.SupportsIndex = 1.0) -> None:
        """
        matrix_world: 4x4 array-like (the camera object's world matrix, rows as in Blender).
        type: "PERSP" | "ORTHO"; sensor_fit: "AUTO" | "HORIZONTAL" | "VERTICAL".
        width, height: the final pixel resolution (resolution_x/y * resolution_percentage / 100).
        Raises ValueError for a bad enum, non-positive lens/sensor/ortho_scale/size/pixel aspect,
        clip_start >= clip_end, or a non-affine / non-invertible matrix_world.
        """
    def __repr__(self) -> str:
        ...
    def depth_of(self, points: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        View-space depth (along the camera's -Z) of (..., 3) world points -> (...).
        """
    def project(self, points: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        Continuous pixel coordinates (..., 2) of (..., 3) world points: the inverse of ray(). Perspective:
        NaN for points at depth <= 0.
        """
    def ray(self, px: typing.SupportsFloat | typing.SupportsIndex, py: typing.SupportsFloat | typing.SupportsIndex) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
        """
        (origin (3,), direction (3,)) of the ray through continuous pixel coordinate (px, py).
        """
    def rays(self, samples: typing.SupportsInt | typing.SupportsIndex = 1, jitter: bool = True, seed: typing.SupportsInt | typing.SupportsIndex = 0) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64]]:
        """
        Rays of every pixel: (origins, directions), each (H, W, 3) for samples == 1 (pixel centres) or
        (H, W, samples**2, 3) for n x n samples per pixel. Row 0 is the bottom row. Sample s = sy*n + sx
        of pixel (col, row) is at (col + (sx + u)/n, row + (sy + v)/n): u = v = 0.5 with jitter=False (a
        regular grid), else u, v in [0, 1) from a fixed hash of (seed, col, row, s) (deterministic).
        """
    @property
    def clip_end(self) -> float:
        ...
    @property
    def clip_start(self) -> float:
        ...
    @property
    def effective_sensor_fit(self) -> str:
        """
        'HORIZONTAL' or 'VERTICAL': the fit AUTO resolves to.
        """
    @property
    def height(self) -> int:
        ...
    @property
    def lens(self) -> float:
        ...
    @property
    def matrix_camera_to_world(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        matrix_world with normalised axes (Blender's matrix_world.normalized()).
        """
    @property
    def matrix_world(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        The matrix as given (4x4 copy, scale included).
        """
    @property
    def ortho_scale(self) -> float:
        ...
    @property
    def pixel_aspect_x(self) -> float:
        ...
    @property
    def pixel_aspect_y(self) -> float:
        ...
    @property
    def position(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def projection_matrix(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        OpenGL-style projection, as Object.calc_matrix_camera(depsgraph, x=width, y=height, scale_x=pixel_aspect_x, scale_y=pixel_aspect_y).
        """
    @property
    def sensor_fit(self) -> str:
        ...
    @property
    def sensor_height(self) -> float:
        ...
    @property
    def sensor_width(self) -> float:
        ...
    @property
    def shift_x(self) -> float:
        ...
    @property
    def shift_y(self) -> float:
        ...
    @property
    def t_max(self) -> float:
        """
        clip_end - clip_start: the ray parameter at the far plane.
        """
    @property
    def type(self) -> str:
        ...
    @property
    def view_matrix(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        World -> camera space: the inverse of matrix_camera_to_world.
        """
    @property
    def width(self) -> int:
        ...
def chessboard_distance(mask: numpy.ndarray, max_distance: typing.SupportsInt | typing.SupportsIndex = -1, dtype: str = 'int32') -> numpy.ndarray:
    """
    Chessboard distance of every False voxel of a 3-D C- or F-contiguous bool/uint8 mask to the
    nearest True voxel (0 on True voxels), clamped at max_distance when it is >= 0, as `dtype`
    ('int32', 'uint16' or 'uint8') in the mask's memory order. Without any True voxel every value is
    max_distance, or -1 (int32 only) when max_distance < 0.
    """
def label_stats(volume: numpy.ndarray) -> tuple[numpy.typing.NDArray[numpy.int64], numpy.typing.NDArray[numpy.int64]]:
    """
    Distinct values of an integer 3-D array and their voxel counts (sorted).
    """
ALGORITHMS: tuple = ('fvt', 'cd', 'cd_tabulated', 'cd_scaled', 'octree')
CAST_OUTPUTS: tuple = ('hit', 't', 'position', 'normal', 'label', 'voxel', 'steps', 'traversed')
DEFAULT_RENDER_OUTPUTS: tuple = ('shaded', 'depth', 'position', 'normal', 'label')
MAX_LABEL: int = 2147483647
MAX_RESOLUTION: int = 16777216
MAX_SAMPLES: int = 64
MAX_VOXELS: int = 1099511627776
MODES: tuple = ('zero_order', 'trilinear_center', 'trilinear_vertex', 'smooth')
RENDER_OUTPUTS: tuple = ('shaded', 'depth', 'position', 'normal', 'label', 'steps')
SMOOTH_SCALE: float = 1024.0

"""Frame ranges as the command line and the scripting API take them.

``parse_frames("1-48")`` -> ``[1, 2, ..., 48]``. A spec is a comma-separated list of frames and
ranges; a range is ``A-B`` or Blender's own ``A..B`` (the form of ``blender -f``, which also
reads negative frames: ``-5..-1``), both inclusive; an optional step follows ``:``
(``1-48:2``). Frames keep the order given, each once. The paths the frames are written to are
Blender's (``RenderSettings.frame_path``): ``#`` runs are replaced by the zero-padded frame
number there, so nothing here repeats that rule.
"""

from __future__ import annotations

import re

#: Blender's frame limits (``MAXFRAME``): ``Scene.frame_set`` clamps a frame beyond them, so frame
#: 2000000 would be cast at 1048574 and written under the name of 2000000.
MAX_FRAME = 1048574
#: The first frame a render can start at (``Scene.frame_start``'s minimum); casts take negative frames.
MIN_RENDER_FRAME = 0

_RANGE = re.compile(r"^\s*(-?\d+)\s*(?:(?:\.\.|-)\s*(-?\d+)\s*)?(?::\s*(\d+)\s*)?$")


def parse_frames(spec: str) -> list[int]:
    """The frames named by ``spec`` (see the module docstring); ValueError says what is wrong."""
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"no frames given (expected e.g. '1-48' or '1,5,10..20'), got {spec!r}")
    frames: dict[int, None] = {}
    for part in spec.split(","):
        m = _RANGE.match(part)
        if m is None:
            raise ValueError(f"bad frame range {part.strip()!r} in {spec!r}: expected N, A-B, A..B or A-B:STEP")
        first = int(m.group(1))
        last = first if m.group(2) is None else int(m.group(2))
        step = 1 if m.group(3) is None else int(m.group(3))
        if step < 1:
            raise ValueError(f"frame step must be >= 1 in {part.strip()!r}")
        if last < first:
            raise ValueError(f"frame range {part.strip()!r} ends before it starts")
        check_frames((first, last))
        for f in range(first, last + 1, step):
            frames[f] = None
    return list(frames)


def check_frames(frames, minimum: int = -MAX_FRAME) -> list[int]:
    """``frames`` as ints, each in ``minimum`` .. ``MAX_FRAME`` (Blender clamps the others to the
    limit silently); ValueError names the first that is not."""
    out = []
    for f in frames:
        try:
            n = int(f)
        except (TypeError, ValueError, OverflowError):  # (OverflowError: an infinite float)
            n = None
        if n is None or n != f or isinstance(f, bool):
            raise ValueError(f"a frame must be an integer, not {f!r}")
        if not minimum <= n <= MAX_FRAME:
            raise ValueError(f"frame {n} is outside Blender's frames {minimum} .. {MAX_FRAME}")
        out.append(n)
    return out


def runs(frames) -> list[tuple[int, int]]:
    """Consecutive runs of ``frames`` as (first, last) pairs, in the order given: what
    ``blender -s A -e B -a`` (or a render with frame_start/frame_end) renders in one go."""
    out: list[tuple[int, int]] = []
    for f in frames:
        if out and f == out[-1][1] + 1:
            out[-1] = (out[-1][0], f)
        else:
            out.append((f, f))
    return out

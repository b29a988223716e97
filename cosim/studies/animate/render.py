"""Rendering an animation to a file: options, the movie writers, atomic output.

:func:`animate` checks every input before the first frame, renders into a
temporary file beside ``--out`` and renames it, so a failure leaves nothing.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from furuta_model import PendulumParameters
from matplotlib import animation
from PIL import Image

from cosim.results import ResultFileError, atomic_path, check_writable

from .runs import AnimationError, frame_times, read_track
from .scene import DPI, build_figure, draw_frame, stamp_decimals

#: Output formats by file extension, and the matplotlib writer of each.
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}
DEFAULT_FPS = 25
#: Default pixel size of one panel (width, height); the image is the panels side by side.
PANEL_SIZE = (300, 320)


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` [px] of the whole image."""
    width, sep, height = text.lower().partition("x")
    try:
        size = (int(width), int(height))
    except ValueError:
        size = None
    if not sep or size is None or min(size) < 16 or max(size) > 8192:
        raise AnimationError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, each 16 to 8192")
    return size


class PalettePillowWriter(animation.PillowWriter):
    """matplotlib's PillowWriter keeping each frame in 256 colours, as the GIF has them.

    PillowWriter holds every frame as RGB until the end: 3 bytes per pixel, 217 MB
    for the demo's 251 frames of 900 x 320 px.  As a palette image (the conversion
    Pillow makes anyway when it writes a GIF: the file is byte for byte the same) a
    frame takes 1 byte per pixel; the demo's peak memory was 262 MB against 474 MB.
    """

    def grab_frame(self, **savefig_kwargs):
        super().grab_frame(**savefig_kwargs)
        self._frames[-1] = self._frames[-1].convert("P", palette=Image.Palette.ADAPTIVE)


def ffmpeg_path() -> str | None:
    """The ffmpeg that writes MP4s: the one on PATH, else imageio-ffmpeg's (a dependency
    that ships a static build); None if neither.  matplotlib is pointed at it."""
    if animation.writers.is_available("ffmpeg"):
        return str(animation.FFMpegWriter.bin_path())
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:  # the package without its binary (an unsupported platform)
        return None
    import matplotlib

    matplotlib.rcParams["animation.ffmpeg_path"] = exe
    return exe if animation.writers.is_available("ffmpeg") else None


def make_writer(suffix: str, fps: int):
    """The matplotlib movie writer of an output extension (``.gif``, ``.mp4``)."""
    if suffix not in WRITERS:
        raise AnimationError(
            f"--out: unknown extension {suffix or '(none)'!r}; known: {', '.join(WRITERS)}"
        )
    if suffix == ".mp4":
        if ffmpeg_path() is None:
            raise AnimationError(
                "--out .mp4 needs ffmpeg, which is not installed (not on "
                "PATH, no imageio-ffmpeg); write a .gif instead"
            )
        return animation.FFMpegWriter(fps=fps)
    return PalettePillowWriter(fps=fps)


@dataclass(frozen=True)
class AnimationSummary:
    """What :func:`animate` wrote: path, frame count, image size [px], render time [s]."""

    path: Path
    frames: int
    size: tuple[int, int]
    seconds: float


def animate(
    paths,
    out,
    labels=None,
    fps: int = DEFAULT_FPS,
    speed: float = 1.0,
    size: tuple[int, int] | None = None,
    plant: dict | None = None,
) -> AnimationSummary:
    """Render the run CSVs ``paths`` side by side into ``out`` (``.gif``, or ``.mp4`` with ffmpeg).

    Everything is checked before the first frame; the file is written to a
    temporary name beside ``out`` and renamed, so a failure leaves nothing.

    Raises
    ------
    AnimationError
        Bad input; the message names the file or the option.
    cosim.results.ResultFileError
        ``out`` cannot be written.
    """
    paths = [Path(p) for p in paths]
    out = Path(out)
    if not paths:
        raise AnimationError("no run CSV given")
    if labels and len(labels) != len(paths):
        raise AnimationError(
            f"{len(labels)} --label for {len(paths)} run CSVs; give one per CSV, in order"
        )
    if not (isinstance(fps, int) and 1 <= fps <= 100):
        raise AnimationError(f"--fps must be a whole number from 1 to 100, got {fps!r}")
    if not (math.isfinite(speed) and speed > 0):
        raise AnimationError(f"--speed must be finite and > 0, got {speed!r}")
    try:
        params = PendulumParameters().with_values(**(plant or {}))
    except ValueError as exc:
        raise AnimationError(str(exc)) from None
    writer = make_writer(out.suffix.lower(), fps)
    tracks = [read_track(p, labels[i] if labels else None) for i, p in enumerate(paths)]
    size = size or (PANEL_SIZE[0] * len(tracks), PANEL_SIZE[1])
    start = min(float(t.time[0]) for t in tracks)
    times = frame_times(start, max(float(t.time[-1]) for t in tracks), fps, speed)
    check_writable(out)

    began = time.perf_counter()
    fig, panels, stamp = build_figure(tracks, params, size)
    for panel in panels:
        panel.rows = panel.track.rows_at(times)
    decimals = stamp_decimals(fps, speed)
    with atomic_path(out, suffix=out.suffix) as tmp:
        with writer.saving(fig, str(tmp), DPI):
            for n, t in enumerate(times):
                draw_frame(panels, stamp, params, n, float(t), speed, decimals)
                writer.grab_frame()
    return AnimationSummary(out, len(times), size, time.perf_counter() - began)


def command(args) -> int:
    """The ``animate`` command of :mod:`cosim.cli` (parsed arguments); exit status 0 or 2."""
    try:
        summary = animate(
            args.runs,
            args.out,
            labels=args.label,
            fps=args.fps,
            speed=args.speed,
            size=parse_size(args.size) if args.size else None,
            plant=dict(args.plant),
        )
    except (AnimationError, ResultFileError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    width, height = summary.size
    print(
        f"wrote {summary.path} ({summary.frames} frames, {width}x{height} px, "
        f"{args.fps} fps, {args.speed:g} x real time) in {summary.seconds:.1f} s"
    )
    return 0

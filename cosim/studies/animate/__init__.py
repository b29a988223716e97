"""``python -m cosim animate``: logged runs as a 3D animation, side by side (GIF or MP4).

May import the master (``cosim``: results, the CSV columns), furuta_model, numpy, pandas,
matplotlib and Pillow.

=========  ===============================================================
``runs``   run CSVs read and checked into tracks; the frame times
``scene``  the geometry of arm and pendulum; the panels and their artists
``render`` the options, the movie writers, atomic output: :func:`animate`
=========  ===============================================================

The public names are re-exported here: ``from cosim.studies.animate import animate``.
"""

from .render import (
    DEFAULT_FPS,
    PANEL_SIZE,
    WRITERS,
    AnimationSummary,
    PalettePillowWriter,
    animate,
    command,
    make_writer,
    parse_size,
)
from .runs import MAX_FRAMES, AnimationError, Track, frame_times, read_track
from .scene import DPI, Panel, arm_and_pendulum, build_figure, draw_frame, stamp_decimals

__all__ = [
    "DEFAULT_FPS",
    "DPI",
    "MAX_FRAMES",
    "PANEL_SIZE",
    "WRITERS",
    "AnimationError",
    "AnimationSummary",
    "PalettePillowWriter",
    "Panel",
    "Track",
    "animate",
    "arm_and_pendulum",
    "build_figure",
    "command",
    "draw_frame",
    "frame_times",
    "make_writer",
    "parse_size",
    "read_track",
    "stamp_decimals",
]

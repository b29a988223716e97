"""Draw the FMUs' icons, ``fmu_src/embedded/furuta_fmus/<Model>/icon.png``:
``python tools/draw_icons.py``.

The icons are committed (one file per model, which every edition ships:
:mod:`fmu_src.packaging.documentation`), so the build reads bytes and does not
draw; run this only to change them.  Pillow, no anti-aliasing randomness: the
same Pillow gives the same bytes.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
SIZE = 128
ARM, POLE, BOB = (40, 90, 200), (200, 40, 40), (120, 20, 20)


def pendulum(draw: ImageDraw.ImageDraw, lean: float = 0.35) -> None:
    """The Furuta pendulum seen slightly from above: base post, arm, pendulum leaning
    ``lean`` rad."""
    cx, base_y = SIZE // 2, 104
    draw.ellipse((cx - 40, base_y - 8, cx + 40, base_y + 8), outline=(150, 150, 150), width=2)
    draw.rectangle((cx - 5, 64, cx + 5, base_y), fill=(110, 110, 110))
    tip = (cx + 38, 70)
    draw.line((cx, 64, *tip), fill=ARM, width=7)
    top = (tip[0] - 62 * math.sin(lean), tip[1] - 62 * math.cos(lean))
    draw.line((*tip, *top), fill=POLE, width=6)
    draw.ellipse((top[0] - 8, top[1] - 8, top[0] + 8, top[1] + 8), fill=BOB)


def controller(draw: ImageDraw.ImageDraw) -> None:
    """A controller box in front of a small pendulum."""
    draw.rounded_rectangle((6, 70, 66, 122), radius=8, fill=(235, 240, 250), outline=ARM, width=3)
    draw.text((16, 80), "SMC", fill=ARM)
    draw.text((16, 98), "+ANN", fill=ARM)


def icon(model: str) -> Image.Image:
    img = Image.new("RGBA", (SIZE, SIZE), (255, 255, 255, 0))
    draw = ImageDraw.Draw(img)
    pendulum(draw)
    if model == "SmcAnnController":
        controller(draw)
    return img


def main() -> int:
    for folder in sorted((ROOT / "fmu_src" / "embedded" / "furuta_fmus").iterdir()):
        if (folder / "variables.py").is_file():
            icon(folder.name).save(folder / "icon.png", optimize=True)
            print(folder / "icon.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Headless 2-D drawing for ``rgb_array`` frames (no display, no pygame).

A :class:`Canvas` maps a rectangle of world coordinates (metres, y up) onto an image and
draws filled polygons, circles and thick segments with Pillow. The planar environments,
the design plots and the top-down views of the 3-D environments all draw through it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

__all__ = ["COLORS", "Canvas", "save_animation"]

Color = tuple[int, int, int]

COLORS: dict[str, Color] = {
    "background": (245, 245, 240),
    "tool": (52, 101, 164),
    "object": (204, 0, 0),
    "goal": (115, 210, 22),
    "static": (85, 87, 83),
    "cage": (252, 175, 62),
    "text": (46, 52, 54),
}


class Canvas:
    """A world-to-pixel canvas.

    Args:
        xlim: ``(x_min, x_max)`` of the visible world rectangle.
        ylim: ``(y_min, y_max)`` of the visible world rectangle (y points up).
        width: Image width in pixels; the height follows from the aspect ratio.
        background: Fill colour.
    """

    def __init__(
        self,
        xlim: tuple[float, float],
        ylim: tuple[float, float],
        width: int = 480,
        background: Color = COLORS["background"],
    ) -> None:
        (x0, x1), (y0, y1) = xlim, ylim
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"empty world rectangle {xlim} x {ylim}")
        self.scale = width / (x1 - x0)
        self.x0, self.y1 = x0, y1
        height = max(1, round((y1 - y0) * self.scale))
        self.image = Image.new("RGB", (width, height), background)
        self.draw = ImageDraw.Draw(self.image)

    def px(self, points: Iterable[Sequence[float]]) -> list[tuple[float, float]]:
        """World points to pixel coordinates."""
        s = self.scale
        return [((p[0] - self.x0) * s, (self.y1 - p[1]) * s) for p in points]

    def polygon(
        self,
        points: Iterable[Sequence[float]],
        fill: Color,
        outline: Color | None = None,
    ) -> None:
        pts = self.px(points)
        if len(pts) >= 3:
            self.draw.polygon(pts, fill=fill, outline=outline)

    def circle(
        self,
        center: Sequence[float],
        radius: float,
        fill: Color | None,
        outline: Color | None = None,
        width: int = 1,
    ) -> None:
        (cx, cy), r = self.px([center])[0], radius * self.scale
        self.draw.ellipse(
            [cx - r, cy - r, cx + r, cy + r], fill=fill, outline=outline, width=width
        )

    def segment(
        self, a: Sequence[float], b: Sequence[float], width: float, fill: Color
    ) -> None:
        """A segment of world thickness ``width`` (with round caps)."""
        pa, pb = self.px([a, b])
        w = max(1, round(width * self.scale))
        self.draw.line([pa, pb], fill=fill, width=w)
        r = w / 2
        for cx, cy in (pa, pb):
            self.draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=fill)

    def text(
        self, xy_px: tuple[float, float], text: str, fill: Color = COLORS["text"]
    ) -> None:
        self.draw.text(xy_px, text, fill=fill)

    def to_array(self) -> np.ndarray:
        """``H x W x 3`` uint8 array."""
        return np.asarray(self.image, dtype=np.uint8).copy()


def save_animation(
    frames: Sequence[np.ndarray], path: str | Path, *, frame_ms: int = 60
) -> dict[str, str]:
    """Write ``frames`` (``H x W x 3`` uint8) as an animated GIF at ``path`` (``.gif``
    added unless it ends so), and a filmstrip of six of them, evenly spaced, as a PNG
    beside it.

    Returns:
        The two files, as ``{"gif": ..., "filmstrip": ...}``.
    """
    if not frames:
        raise ValueError("save_animation needs at least one frame")
    gif = Path(path)
    if gif.suffix.lower() != ".gif":
        gif = gif.with_name(gif.name + ".gif")
    gif.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    images[0].save(
        gif, save_all=True, append_images=images[1:], duration=frame_ms, loop=0
    )
    picks = np.linspace(0, len(images) - 1, min(6, len(images))).round().astype(int)
    png = gif.with_suffix(".png")
    Image.fromarray(np.concatenate([frames[i] for i in picks], axis=1)).save(png)
    return {"gif": str(gif), "filmstrip": str(png)}

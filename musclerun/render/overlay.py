"""The text overlay of a frame: the simulated time (top left) and the muscle colour key
(bottom left), stamped into the pixels with a built-in 5 x 7 bitmap font
(``mujoco.Renderer`` draws no text offscreen)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from musclerun.render.muscles import PULL_RGBA, SLACK_RGBA

TEXT_RGB = (255, 255, 255)  # overlay text
TEXT_BOX_ALPHA = 0.6  # darkening of the box behind the overlay text

_GLYPHS: dict[str, tuple[str, ...]] = {
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "=": (".....", ".....", "#####", ".....", "#####", ".....", "....."),
    " ": (".....",) * 7,
    "t": (".#...", ".#...", "####.", ".#...", ".#...", ".#..#", "..##."),
    "s": (".....", ".....", ".###.", "#....", ".###.", "....#", "####."),
    "N": ("#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#", "#...#"),
    "F": ("#####", "#....", "#....", "####.", "#....", "#....", "#...."),
    "a": (".....", ".....", ".###.", "....#", ".####", "#...#", ".####"),
    "m": (".....", ".....", "##.#.", "#.#.#", "#.#.#", "#.#.#", "#.#.#"),
    "x": (".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"),
    "y": (".....", ".....", "#...#", "#...#", ".####", "....#", ".###."),
}
_GLYPH_H, _GLYPH_W = 7, 5


def _text_mask(text: str, scale: int) -> npt.NDArray[np.bool_]:
    """The pixels of ``text`` in the bitmap font, ``scale`` px per font pixel, shape
    (7 scale, (6 len - 1) scale); characters without a glyph are blanks."""
    blank = np.zeros((_GLYPH_H, _GLYPH_W), dtype=bool)
    gap = np.zeros((_GLYPH_H, 1), dtype=bool)
    parts: list[npt.NDArray[np.bool_]] = []
    for ch in text:
        rows = _GLYPHS.get(ch)
        glyph = blank if rows is None else np.array([[c == "#" for c in r] for r in rows])
        parts += [glyph, gap]
    mask = np.concatenate(parts[:-1], axis=1) if parts else blank[:, :0]
    return np.kron(mask, np.ones((scale, scale), dtype=bool)).astype(bool)


def _clip_box(
    frame: npt.NDArray[np.uint8], x: int, y: int, h: int, w: int
) -> tuple[slice, slice, slice, slice] | None:
    """Frame and patch slices of an (h, w) patch at (x, y), clipped to the frame."""
    fh, fw = frame.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, fw), min(y + h, fh)
    if x1 <= x0 or y1 <= y0:
        return None
    return slice(y0, y1), slice(x0, x1), slice(y0 - y, y1 - y), slice(x0 - x, x1 - x)


class Overlay:
    """Stamps the simulated time (top left) and the muscle colour key (bottom left).

    Sizes scale with the frame height (1 font pixel per 160 px of height, at least 1).
    """

    def __init__(self, height: int, key: tuple[str, str] | None) -> None:
        self.scale = max(1, height // 160)
        self.pad = 2 * self.scale
        self.key = None if key is None else self._key_patch(key)

    def _key_patch(
        self, key: tuple[str, str]
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_]]:
        """The colour key as an RGB patch and the mask of its pixels (boxed labels, bar)."""
        k, pad = self.scale, self.pad
        left, right = _text_mask(key[0], k), _text_mask(key[1], k)
        bar_w, bar_h = 40 * k, _GLYPH_H * k
        h = _GLYPH_H * k + 2 * pad
        w = left.shape[1] + right.shape[1] + bar_w + 4 * pad + 2 * pad
        rgb = np.zeros((h, w, 3), dtype=np.float64)
        inside = np.ones((h, w), dtype=bool)
        x = pad
        for part in (left, None, right):
            if part is None:  # the bar: slack (activity 0) to pulling with F_ref (1)
                a = np.linspace(0.0, 1.0, bar_w)[:, None]
                colours = (1.0 - a) * np.array(SLACK_RGBA[:3]) + a * np.array(PULL_RGBA[:3])
                rgb[pad : pad + bar_h, x : x + bar_w] = 255.0 * colours[None, :, :]
                x += bar_w + 2 * pad
                continue
            ph, pw = part.shape
            rgb[pad : pad + ph, x : x + pw][part] = TEXT_RGB
            x += pw + 2 * pad
        return rgb.astype(np.uint8), inside

    def _stamp(self, frame: npt.NDArray[np.uint8], x: int, y: int, text: str) -> None:
        mask = _text_mask(text, self.scale)
        h, w = mask.shape[0] + 2 * self.pad, mask.shape[1] + 2 * self.pad
        box = _clip_box(frame, x, y, h, w)
        if box is None:
            return
        fy, fx, py, px = box
        region = frame[fy, fx]
        region[:] = (region * (1.0 - TEXT_BOX_ALPHA)).astype(np.uint8)
        full = np.zeros((h, w), dtype=bool)
        full[self.pad : self.pad + mask.shape[0], self.pad : self.pad + mask.shape[1]] = mask
        region[full[py, px]] = TEXT_RGB

    def draw(self, frame: npt.NDArray[np.uint8], time_s: float) -> npt.NDArray[np.uint8]:
        """``frame`` (h, w, 3) with the overlay, changed in place and returned."""
        out = np.ascontiguousarray(frame)
        self._stamp(out, self.pad, self.pad, f"t = {time_s:.2f} s")
        if self.key is not None:
            rgb, _ = self.key
            y = out.shape[0] - rgb.shape[0] - self.pad
            box = _clip_box(out, self.pad, y, rgb.shape[0], rgb.shape[1])
            if box is not None:
                fy, fx, py, px = box
                region = out[fy, fx]
                patch = rgb[py, px]
                dark = (region * (1.0 - TEXT_BOX_ALPHA)).astype(np.uint8)
                region[:] = np.where(patch.any(axis=-1, keepdims=True), patch, dark)
        return out

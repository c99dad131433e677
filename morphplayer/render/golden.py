"""Image comparison for regression (golden) images.

Used by ``morphplayer render --golden DIR`` and by the pytest harness in
``tests/render/``.  Three numbers decide, each catching a different mistake:

- ``bad_fraction``: the fraction of pixels where some channel differs by more
  than ``pixel_threshold`` (default 12 of 255).  A limb posed wrongly moves a
  few hundred pixels a long way: at 320x180 a 15-degree error at one joint
  changes 0.3 % - 3 % of the pixels; the default limit is 0.1 %.
- ``mean_error``: the mean absolute difference over all pixels and channels,
  in 0..1.  A colour that is slightly wrong everywhere on a figure changes
  every pixel a little and may not cross the per-pixel threshold; the mean
  catches it (limit 1e-3: e.g. a figure covering 10 % of the image whose
  colour is off by 8/255 in one channel averages 1e-3 over three channels).
- ``block_error``: the largest difference of the *mean* colour of a 16x16
  block, per channel (limit 3/255).  A figure whose colour is a little off
  (10/255 in one channel, too little for the per-pixel threshold, too small
  an area for the image mean) shifts the mean of every block it covers;
  rounding noise and anti-aliasing differences along edges average out in a
  block (and 16 is a multiple of the 8x8 dissolve dither, so dithered
  pixels average out too).

Rendering on the same GL implementation is deterministic (Mesa llvmpipe
gives identical images run to run), so the tolerances only have to absorb
another Mesa/driver's rounding and anti-aliasing, which stays below both.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, atomic_write


@dataclass(frozen=True)
class Tolerance:
    pixel_threshold: int = 12         # 0..255 per channel
    max_bad_fraction: float = 1e-3    # of the pixels
    max_mean_error: float = 1e-3      # mean |a - b| / 255 over pixels and channels
    block: int = 16                   # block size for block_error
    max_block_error: float = 3.0      # 0..255: largest |mean(a) - mean(b)| of a block, per channel


DEFAULT_TOLERANCE = Tolerance()


@dataclass
class Comparison:
    ok: bool
    bad_fraction: float
    mean_error: float
    max_error: int
    message: str
    block_error: float = 0.0


def compare_images(actual: np.ndarray, expected: np.ndarray,
                   tol: Tolerance = DEFAULT_TOLERANCE) -> Comparison:
    """Compare two ``(H, W, C)`` uint8 images (C = 3 or 4; alpha ignored)."""
    a = np.asarray(actual)[..., :3]
    e = np.asarray(expected)[..., :3]
    if a.shape != e.shape:
        return Comparison(False, 1.0, 1.0, 255,
                          f"size {a.shape[1]}x{a.shape[0]} differs from the golden's {e.shape[1]}x{e.shape[0]}")
    signed = a.astype(np.int16) - e.astype(np.int16)
    d = np.abs(signed)
    per_pixel = d.max(axis=2)
    bad = float(np.mean(per_pixel > tol.pixel_threshold))
    mean = float(d.mean() / 255.0)
    block = block_error(signed, tol.block)
    ok = bad <= tol.max_bad_fraction and mean <= tol.max_mean_error and block <= tol.max_block_error
    msg = (f"{bad * 100:.3f}% of pixels differ by more than {tol.pixel_threshold}/255 "
           f"(limit {tol.max_bad_fraction * 100:.3f}%), mean error {mean:.2e} "
           f"(limit {tol.max_mean_error:.1e}), block error {block:.1f}/255 (limit "
           f"{tol.max_block_error:g}), largest {int(d.max())}/255")
    return Comparison(ok, bad, mean, int(d.max()), msg, block)


def block_error(signed: np.ndarray, size: int = 16) -> float:
    """Largest |mean difference| over ``size x size`` blocks, per channel
    (partial blocks at the right/bottom edges count as blocks too)."""
    h, w, c = signed.shape
    ph, pw = -h % size, -w % size
    s = np.pad(signed.astype(np.float64), ((0, ph), (0, pw), (0, 0)))
    cnt = np.pad(np.ones((h, w)), ((0, ph), (0, pw)))
    hb, wb = s.shape[0] // size, s.shape[1] // size
    sums = s.reshape(hb, size, wb, size, c).sum(axis=(1, 3))
    n = cnt.reshape(hb, size, wb, size).sum(axis=(1, 3))
    return float(np.abs(sums / n[..., None]).max()) if sums.size else 0.0


def diff_image(actual: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """Side by side: expected | actual | difference (amplified 4x, red where a
    pixel is over the threshold), ``(H, 3W, 3)`` uint8, for a person to read."""
    a = np.asarray(actual)[..., :3]
    e = np.asarray(expected)[..., :3]
    if a.shape != e.shape:
        h = max(a.shape[0], e.shape[0])
        pad = lambda x: np.pad(x, ((0, h - x.shape[0]), (0, 0), (0, 0)))
        return np.concatenate([pad(e), pad(a)], axis=1)
    d = np.abs(a.astype(np.int16) - e.astype(np.int16))
    grey = np.clip(d.max(axis=2) * 4, 0, 255).astype(np.uint8)
    heat = np.stack([grey, grey, grey], axis=2)
    over = d.max(axis=2) > DEFAULT_TOLERANCE.pixel_threshold
    heat[over] = (255, 40, 40)
    return np.concatenate([e, a, heat], axis=1)


def load_png(path) -> np.ndarray:
    """A PNG as ``(H, W, 3)`` uint8 (InputError if unreadable)."""
    from PIL import Image, UnidentifiedImageError
    p = Path(path)
    if not p.exists():
        raise InputError(p, "golden image not found")
    try:
        with Image.open(p) as im:
            return np.asarray(im.convert("RGB"))
    except (UnidentifiedImageError, OSError) as e:
        raise InputError(p, f"cannot read image ({e})") from None


def save_png(path, image: np.ndarray, compress_level: int = 6) -> None:
    """Write ``(H, W, 3|4)`` uint8 atomically."""
    from PIL import Image
    with atomic_write(path) as f:
        Image.fromarray(np.ascontiguousarray(image)).save(f, "PNG", compress_level=compress_level)

"""Raster images (PNG, JPG, BMP, GIF, TIFF) to one silhouette contour.

Otsu threshold, the largest region's outline, lightly smoothed.  The
background is the class that covers most of the image border.  The pixel
caps of :mod:`auxfab.io.limits` are checked from the header before decoding.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from ..core.errors import InputFormatError
from . import limits
from .contour import largest_contour

__all__ = ["read_image", "IMAGE_SUFFIXES", "IMAGE_FORMATS"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff")
#: The formats PIL may decode: never EPS (which runs Ghostscript) or another plugin by content.
IMAGE_FORMATS = ("PNG", "JPEG", "BMP", "GIF", "TIFF")


def read_image(path: str | os.PathLike, smooth: float = 1.0) -> np.ndarray:
    """The outline of the largest region of a raster image (PNG, JPG, ...).

    The image is converted to grey (transparent pixels count as white),
    thresholded with Otsu's method and the class covering most of the border
    is taken as background.  The largest foreground region's outer outline
    is traced (marching squares) after a light Gaussian blur of ``smooth``
    pixels.

    Returns
    -------
    (K, 2) float in pixels, CCW, ``y`` up (row 0 is the top).

    Raises
    ------
    InputFormatError
        Unreadable image, a blank (one-colour) image, or no region.
    """
    from scipy import ndimage
    from skimage import filters, measure

    source = str(path)
    grey, factor = _grey_image(limits.read_bytes(path, source), source)
    if float(np.ptp(grey)) < 1e-3:
        raise InputFormatError(f"{source}: the image is blank (one colour everywhere); draw a dark shape on a light "
                               "background")
    t = filters.threshold_otsu(grey)
    dark = grey <= t
    border = np.concatenate([dark[0], dark[-1], dark[:, 0], dark[:, -1]])
    fg = ~dark if border.mean() > 0.5 else dark
    labels, count = ndimage.label(fg)
    if count == 0:
        raise InputFormatError(f"{source}: no shape found in the image")
    sizes = np.bincount(labels.ravel())[1:]
    big = int(np.argmax(sizes)) + 1
    if sizes[big - 1] < 16:
        raise InputFormatError(f"{source}: the largest shape has only {int(sizes[big - 1])} pixels; use a larger "
                               "drawing")
    region = ndimage.binary_fill_holes(labels == big).astype(float)
    region = np.pad(region, 2)
    if smooth > 0:
        region = ndimage.gaussian_filter(region, smooth)
    contours = measure.find_contours(region, 0.5)
    # (row, col) -> (x, y) with y up; undo the padding
    outlines = [np.column_stack([c[:, 1] - 2.0, (region.shape[0] - 1 - c[:, 0]) - 2.0]) for c in contours]
    outline = largest_contour(outlines, source, "no shape found in the image")
    # a reduced image: back to the original's pixels (block centres)
    return outline * factor + (factor - 1) / 2.0 if factor > 1 else outline


def _grey_image(data: bytes, source: str) -> tuple[np.ndarray, int]:
    """``(grey, factor)``: the image's grey levels ``(H, W) float32`` in [0, 1], transparent as white,
    reduced by the integer ``factor`` when it has over :data:`limits.WORK_PIXELS` pixels.

    The pixel count is checked from the header, before anything is decoded.
    """
    from io import BytesIO

    from PIL import Image, UnidentifiedImageError

    if not data:
        raise InputFormatError(f"{source}: the file is empty")
    try:
        # PIL warns on stderr of a "decompression bomb" (refused below) and of corrupt metadata
        # (the image then decodes or raises): the user sees one line, not PIL's warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Image.open(BytesIO(data), formats=IMAGE_FORMATS) as im:
                w, h = im.size
                if w * h > limits.MAX_IMAGE_PIXELS:
                    raise InputFormatError(f"{source}: the image is {w} x {h} pixels ({w * h / 1e6:.0f} megapixels); "
                                           f"auxfab reads images of at most {limits.MAX_IMAGE_PIXELS / 1e6:g} "
                                           "megapixels")
                im.load()
                rgba = im.convert("RGBA")
    except InputFormatError:
        raise
    except Image.DecompressionBombError:  # PIL's own header check, which comes before ours
        pil_cap = 2 * (Image.MAX_IMAGE_PIXELS or 0) / 1e6
        raise InputFormatError(f"{source}: the image header claims over {pil_cap:.0f} "
                               f"megapixels; auxfab reads images of at most {limits.MAX_IMAGE_PIXELS / 1e6:g} "
                               "megapixels") from None
    except UnidentifiedImageError:
        raise InputFormatError(f"{source}: not a readable image (not PNG, JPEG, BMP, GIF or TIFF data)") from None
    except (OSError, ValueError, EOFError, SyntaxError) as exc:  # PIL's decode errors
        raise InputFormatError(f"{source}: not a readable image ({exc})") from None
    factor = int(np.ceil(np.sqrt(w * h / limits.WORK_PIXELS))) if w * h > limits.WORK_PIXELS else 1
    if factor > 1:
        rgba = rgba.reduce(factor)
    a = np.asarray(rgba, np.float32) / np.float32(255.0)
    alpha = a[..., 3]
    grey = (0.299 * a[..., 0] + 0.587 * a[..., 1] + 0.114 * a[..., 2]) * alpha + (1.0 - alpha)
    return grey, factor



"""Image input for detection: read a path or take an array, and make it one gray float image.

Accepted: a path to any file OpenCV can decode, or an array of shape (H, W),
(H, W, 1), (H, W, 2) (gray + alpha), (H, W, 3) (RGB) or (H, W, 4) (RGBA), of
dtype bool, any integer type, or any float type. Arrays are taken to be RGB
(scikit-image's and imageio's order); files are decoded by OpenCV, which gives
BGR, and converted. Alpha is ignored. The result is float32 on a 0..255 scale:
integer images are scaled by their dtype's range, bool images map to 0/255,
float images by their own finite minimum and maximum (so any range works).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import cv2
import numpy as np

from ..errors import DrawError, ImageError

#: Luma weights (ITU-R BT.601, as OpenCV and scikit-image's rgb2gray use near enough) for R, G, B.
RGB_WEIGHTS = np.array([0.299, 0.587, 0.114], dtype=np.float32)

#: Largest image side accepted (guards against memory exhaustion from absurd shapes).
MAX_SIDE = 1 << 15


def read_image(path) -> np.ndarray:
    """Read an image file into an array (gray, or RGB/RGBA in RGB order).

    Raises
    ------
    ImageError
        When the file does not exist, is a directory, or cannot be decoded as an image.
    """
    path = Path(os.fspath(path))
    if not path.exists():
        raise ImageError(f"image file not found: {path}")
    if not path.is_file():
        raise ImageError(f"not a file: {path}")
    data = np.fromfile(str(path), dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        raise ImageError(f"cannot read {path} as an image (unknown format or corrupt file)")
    if image.ndim == 3 and image.shape[2] == 3:
        image = image[:, :, ::-1]
    elif image.ndim == 3 and image.shape[2] == 4:
        image = image[:, :, [2, 1, 0, 3]]
    return image


def to_gray(image) -> np.ndarray:
    """A path or array as a gray float32 image on a 0..255 scale.

    Examples
    --------
    >>> import numpy as np
    >>> to_gray(np.array([[0, 65535]], dtype=np.uint16)).tolist()
    [[0.0, 255.0]]
    >>> to_gray(np.zeros((2, 2, 3), dtype=np.uint8)).shape
    (2, 2)
    """
    if isinstance(image, (str, os.PathLike)):
        image = read_image(image)
    arr = _as_array(image)
    if arr.dtype == np.uint8 and arr.ndim == 2:   # the common case: already on the 0..255 scale
        return arr.astype(np.float32)
    if arr.dtype == bool:
        return _luma(arr.astype(np.float32) * np.float32(255.0)).astype(np.float32)
    if np.issubdtype(arr.dtype, np.integer):
        info = np.iinfo(arr.dtype)
        gray = _luma(arr.astype(np.float64) - float(info.min))
        return (gray * (255.0 / (float(info.max) - float(info.min)))).astype(np.float32)
    return _rescale_float(arr)


def _as_array(image) -> np.ndarray:
    if isinstance(image, (bytes, bytearray)):
        raise ImageError("got bytes; pass a path or an array (decode image bytes with cv2.imdecode)")
    try:
        arr = np.asarray(image)
    except (TypeError, ValueError) as exc:
        raise ImageError(f"the image is not an array of numbers: {exc}") from None
    if not (arr.dtype == bool or np.issubdtype(arr.dtype, np.integer)
            or np.issubdtype(arr.dtype, np.floating)):
        raise ImageError(f"image dtype {arr.dtype} is not supported; use bool, integer or float")
    if arr.ndim not in (2, 3):
        raise ImageError(f"an image must have shape (H, W) or (H, W, C), got {arr.shape}")
    if arr.ndim == 3 and arr.shape[2] not in (1, 2, 3, 4):
        raise ImageError(f"an image needs 1, 2 (gray+alpha), 3 (RGB) or 4 (RGBA) channels, "
                         f"got shape {arr.shape}")
    if arr.size == 0:
        raise ImageError(f"the image is empty (shape {arr.shape})")
    if max(arr.shape[:2]) > MAX_SIDE:
        raise ImageError(f"image side {max(arr.shape[:2])} exceeds the supported maximum {MAX_SIDE}")
    return arr


def _luma(arr: np.ndarray) -> np.ndarray:
    """The gray channel: the first of gray(+alpha), the weighted sum of RGB(A); alpha ignored."""
    if arr.ndim == 2:
        return arr
    if arr.shape[2] in (1, 2):
        return arr[:, :, 0]
    return arr[:, :, :3] @ RGB_WEIGHTS.astype(arr.dtype)


def _rescale_float(arr: np.ndarray) -> np.ndarray:
    if arr.ndim == 2:
        low, high = float(arr.min()), float(arr.max())   # NaN and infinity show here too
        if math.isfinite(low) and math.isfinite(high):
            return _rescale_finite_gray(arr, low, high)
    arr = arr.astype(np.float64, copy=False)
    peak = float(np.max(np.abs(arr))) if np.isfinite(arr).all() else np.nan
    if not np.isfinite(peak):
        _reject_non_finite(arr)
    if peak == 0:
        return np.zeros(arr.shape[:2], dtype=np.float32)
    gray = _luma(arr / peak)
    lo, hi = float(gray.min()), float(gray.max())
    if peak <= 1 and lo >= 0:
        lo, hi = 0.0, 1.0 / peak
    span = hi - lo
    if span <= 1e-12:
        return np.zeros(gray.shape, dtype=np.float32)
    return ((gray - lo) * (255.0 / span)).astype(np.float32)


def _rescale_finite_gray(arr: np.ndarray, low: float, high: float) -> np.ndarray:
    """:func:`_rescale_float` of a finite 2-D array with minimum ``low`` and maximum ``high``,
    in fewer passes: division by the peak is monotonic, so the extremes of ``arr / peak``
    are ``low / peak`` and ``high / peak``."""
    peak = max(abs(low), abs(high))
    if peak == 0:
        return np.zeros(arr.shape, dtype=np.float32)
    gray = arr.astype(np.float64) / peak
    lo, hi = low / peak, high / peak
    if peak <= 1 and lo >= 0:
        lo, hi = 0.0, 1.0 / peak
    span = hi - lo
    if span <= 1e-12:
        return np.zeros(gray.shape, dtype=np.float32)
    gray -= lo
    gray *= 255.0 / span
    return gray.astype(np.float32)


def _reject_non_finite(arr: np.ndarray):
    finite = np.isfinite(arr)
    if not finite.any():
        raise ImageError("the image has no finite values (all NaN or infinite)")
    raise ImageError(f"the image contains {int((~finite).sum())} NaN or infinite values; "
                     "replace them (e.g. with numpy.nan_to_num) before detecting")


def to_rgb8(image) -> np.ndarray:
    """A displayable 8-bit RGB copy of a gray, RGB or RGBA image of any numeric dtype.

    Integer images keep their scale (uint16 is divided by 257); float and other
    images are stretched from their minimum to their maximum.
    """
    img = np.asarray(image)
    if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (1, 3, 4)) or img.size == 0:
        raise DrawError(f"cannot draw on an array of shape {img.shape}: expected (H, W), (H, W, 3) or (H, W, 4)")
    if img.dtype == np.uint8:
        out = img
    elif img.dtype == np.uint16:
        out = (img // 257).astype(np.uint8)
    elif img.dtype == bool:
        out = img.astype(np.uint8) * 255
    elif np.issubdtype(img.dtype, np.number):
        f = img.astype(np.float64)
        finite = np.isfinite(f)
        if not finite.any():
            raise DrawError("cannot draw on an image with no finite pixel")
        lo, hi = float(f[finite].min()), float(f[finite].max())
        out = np.zeros(f.shape, np.uint8) if hi == lo else \
            np.round(255 * (np.where(finite, f, lo) - lo) / (hi - lo)).astype(np.uint8)
    else:
        raise DrawError(f"cannot draw on an image of dtype {img.dtype}")
    if out.ndim == 2 or out.shape[2] == 1:
        return cv2.cvtColor(out.reshape(out.shape[0], out.shape[1]), cv2.COLOR_GRAY2RGB)
    if out.shape[2] == 4:
        return cv2.cvtColor(out, cv2.COLOR_RGBA2RGB)
    return out.copy()


def save_image(path, image) -> None:
    """Write an RGB (or gray) image as PNG or JPEG, by extension; a visionfit error when that fails."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".png", ".jpg", ".jpeg"):
        raise DrawError(f"{path}: write .png, .jpg or .jpeg")
    img = to_rgb8(image)
    try:
        ok = cv2.imwrite(path, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    except cv2.error as exc:
        raise DrawError(f"{path}: cannot write the image ({str(exc).strip().splitlines()[-1]})") from None
    if not ok:
        raise DrawError(f"{path}: cannot write the image (does the folder exist?)")

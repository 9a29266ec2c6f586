"""Images read and written, and made into one gray float image (detection) or 8-bit RGB (drawing).

Accepted: a path to any file OpenCV can decode, or an array of shape (H, W),
(H, W, 1), (H, W, 2) (gray + alpha), (H, W, 3) (RGB) or (H, W, 4) (RGBA), of
dtype bool, any integer type, or any float type. Arrays are taken to be RGB
(scikit-image's and imageio's order); files are decoded by OpenCV, which gives
BGR, and converted. Alpha is ignored. :func:`to_gray` gives float32 on a 0..255
scale that spans the image's own range: its darkest pixel is 0 and its brightest
255, whatever the dtype, so that the same picture at any gain and offset gives the
same detections.

Files are read whole into memory and decoded with ``cv2.imdecode`` (so any file
name the operating system accepts works); before decoding, the header gives the
size (:mod:`visionfit.io.image_header`), and images over ``max_pixels`` are refused.
Files are written with ``cv2.imencode`` and :func:`visionfit.io.files.write_bytes`,
whole or not at all.
"""

from __future__ import annotations

import errno
import math
import os
import stat
from pathlib import Path

import cv2
import numpy as np

from .._arrays import row_blocks
from ..errors import DrawError, ImageError, ParameterError
from .files import describe_os_error, path_text, path_to_read, write_bytes
from .image_header import ORIENTED_FORMATS, apply_orientation, read_header

#: Luma weights (ITU-R BT.601, as OpenCV and scikit-image's rgb2gray use near enough) for R, G, B.
RGB_WEIGHTS = np.array([0.299, 0.587, 0.114], dtype=np.float32)

#: Largest image read or detected in by default, in pixels (100 megapixels): a file
#: whose header claims more is refused before it is decoded (a small compressed file
#: can decode to gigabytes). ``read_image(path, max_pixels=...)`` and
#: ``detect(image, max_pixels=...)`` set another limit.
DEFAULT_MAX_PIXELS = 100_000_000

#: Files shorter than this are no image in any format.
MIN_IMAGE_BYTES = 4

#: File extensions taken for images when files are named or folders are searched (lower case).
IMAGE_SUFFIXES = frozenset({".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".pgm", ".ppm", ".pbm",
                            ".jp2"})

#: The extensions :func:`save_image` writes, and the format each names.
WRITABLE_EXTENSIONS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".tif": "TIFF", ".tiff": "TIFF",
                       ".bmp": "BMP"}

#: The dtype kinds of pixel values: bool, signed and unsigned integers, floats (numpy counts
#: timedelta64 as an integer type; it is not one here).
_PIXEL_KINDS = frozenset("biuf")

#: Rows of pixels converted at a time by :func:`to_gray` hold about this many pixels
#: (bounds the float64 working copy).
_CHUNK_PIXELS = 1 << 20


def check_max_pixels(max_pixels) -> int:
    """``max_pixels`` as an int, or a :class:`ParameterError` when it is not a positive integer."""
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, (int, np.integer)) or max_pixels < 1:
        raise ParameterError(f"max_pixels must be a positive integer number of pixels, got {max_pixels!r}")
    return int(max_pixels)


def read_image(path, *, max_pixels: int = DEFAULT_MAX_PIXELS) -> np.ndarray:
    """Read an image file into an array (gray, or RGB/RGBA in RGB order).

    Parameters
    ----------
    path : str or path-like
        Any file OpenCV can decode. Its EXIF orientation is applied as ``cv2.imread``
        applies it (JPEG, PNG, WebP), so coordinates match OpenCV's.
    max_pixels : int, default :data:`DEFAULT_MAX_PIXELS`
        Largest width x height accepted; larger images are refused, from their header
        when Pillow can read it (PNG, JPEG, TIFF, BMP, WebP, GIF, PNM and more), else
        after decoding.

    Raises
    ------
    ImageError
        When ``path`` is no path, or the file does not exist, is a directory (or another
        thing than a regular file), cannot be read (permission denied), is empty, cannot
        be decoded as an image, or is larger than ``max_pixels``.
    """
    max_pixels = check_max_pixels(max_pixels)
    return decode_image(*_file_bytes(path), max_pixels=max_pixels)


def decode_image(data: bytes, source: str = "the image", *, max_pixels: int = DEFAULT_MAX_PIXELS) -> np.ndarray:
    """Decode the bytes of an image file (an upload, say) as :func:`read_image` decodes a file.

    ``source`` names the image in error messages. The pixel limit, the EXIF
    orientation and the RGB order are :func:`read_image`'s.

    Raises
    ------
    ImageError
        When the bytes are empty, too short or not an image, or the image is larger than
        ``max_pixels``.
    """
    max_pixels = check_max_pixels(max_pixels)
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ImageError(f"cannot read {source} as an image: expected the file's bytes, got {type(data).__name__}")
    data = bytes(data)
    if not data:
        raise ImageError(f"cannot read {source} as an image: the file is empty")
    if len(data) < MIN_IMAGE_BYTES:
        raise ImageError(f"cannot read {source} as an image: {len(data)} bytes is too short to be an image")
    header = read_header(data)
    if header is not None:
        _check_size(source, header.width, header.height, max_pixels)
    image = _decode(source, data)
    _check_size(source, image.shape[1], image.shape[0], max_pixels)
    if header is not None and header.format in ORIENTED_FORMATS:
        image = apply_orientation(image, header.orientation)
    if image.ndim == 3 and image.shape[2] == 3:
        image = image[:, :, ::-1]
    elif image.ndim == 3 and image.shape[2] == 4:
        image = image[:, :, [2, 1, 0, 3]]
    return image


def _file_bytes(path) -> tuple[bytes, str]:
    """The bytes of the image file at ``path`` (str, bytes or path-like) and its name for messages."""
    path = Path(path_to_read(path, "an image file", ImageError))
    try:
        mode = os.stat(path).st_mode
    except ValueError:                      # os.stat's refusal of a NUL character
        raise ImageError(f"not a valid file name (it contains a NUL character): {str(path)!r}") from None
    except OSError as exc:
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise ImageError(f"image file not found: {path}") from None
        raise ImageError(f"cannot read {path}: {describe_os_error(exc)}") from None
    if not stat.S_ISREG(mode):              # a folder, a named pipe (whose open would wait), a device
        raise ImageError(f"not a file: {path}")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise ImageError(f"cannot read {path}: {describe_os_error(exc)}") from None
    return data, str(path)


def _check_size(path, width: int, height: int, max_pixels: int) -> None:
    if width * height > max_pixels:
        raise ImageError(f"{path} is {width}x{height} pixels ({width * height:,}), over the limit of "
                         f"{max_pixels:,} pixels; pass a larger max_pixels to read it")


def _decode(path, data: bytes) -> np.ndarray:
    try:
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise ImageError(f"cannot read {path} as an image ({_cv2_reason(exc)})") from None
    if image is None or image.size == 0:
        raise ImageError(f"cannot read {path} as an image (unknown format or corrupt file)")
    return image


def _cv2_reason(exc: cv2.error) -> str:
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    return lines[-1] if lines else "OpenCV error"


def to_gray(image, *, max_pixels: int = DEFAULT_MAX_PIXELS) -> np.ndarray:
    """A path or array as a gray float32 image whose values span 0..255.

    The gray channel (the first of gray + alpha, the BT.601 luma of RGB(A)) is
    stretched from its own minimum to 0 and its maximum to 255, whatever the dtype
    and its nominal range: the same picture at any gain and offset gives the same
    gray image (to float rounding). A constant image (for floats: one whose spread
    is within a few units in the last place of its values) gives zeros.

    Parameters
    ----------
    image : str, path-like or array_like
        A path (read by :func:`read_image`) or an array (see the module docstring).
    max_pixels : int, default :data:`DEFAULT_MAX_PIXELS`
        Largest width x height accepted.

    Raises
    ------
    ImageError
        For an unreadable file, an empty, wrongly shaped or too large array, an
        unsupported dtype, or NaN or infinite values.

    Examples
    --------
    >>> import numpy as np
    >>> to_gray(np.array([[40, 200]], dtype=np.uint16)).tolist()
    [[0.0, 255.0]]
    >>> to_gray(np.zeros((2, 2, 3), dtype=np.uint8)).shape
    (2, 2)
    """
    max_pixels = check_max_pixels(max_pixels)
    if isinstance(image, (str, os.PathLike)):
        image = read_image(image, max_pixels=max_pixels)
    arr = _as_array(image, max_pixels)
    if arr.dtype == bool:
        arr = arr.view(np.uint8)
    lo, hi, luma = _gray_range(arr)
    if hi - lo <= _rounding_spread(arr.dtype, lo, hi):
        return np.zeros(arr.shape[:2], dtype=np.float32)
    if arr.dtype.kind in "iu" and arr.dtype.itemsize == 1 and (arr.ndim == 2 or arr.shape[2] in (1, 2)):
        return _stretched_levels(arr if arr.ndim == 2 else arr[:, :, 0], lo, hi)
    if luma is not None:
        return _stretched(luma, lo, hi).astype(np.float32)
    out = np.empty(arr.shape[:2], dtype=np.float32)
    for rows in row_blocks(arr.shape[0], arr.shape[1], _CHUNK_PIXELS):
        out[rows] = _stretched(_luma(arr[rows]), lo, hi)
    return out


def _stretched(gray: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``(gray - lo) / (hi - lo) * 255`` in place (float64), in halves when ``hi - lo``
    overflows (values near the ends of the float64 range)."""
    if math.isfinite(hi - lo):
        gray -= lo
        gray /= hi - lo
    else:
        gray /= 2
        gray -= lo / 2
        gray /= hi / 2 - lo / 2
    gray *= 255.0
    return gray


def _stretched_levels(plane: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """:func:`_stretched` of an 8-bit gray plane, as float32, through a table of its 256
    possible levels: the same values in one pass."""
    levels = np.arange(256, dtype=np.float64)
    if plane.dtype == np.int8:       # read as uint8, whose level v is the int8 level v - 256 from 128 up
        levels[128:] -= 256
        plane = plane.view(np.uint8)
    return cv2.LUT(np.ascontiguousarray(plane), _stretched(levels, lo, hi).astype(np.float32))


def _as_array(image, max_pixels: int) -> np.ndarray:
    if isinstance(image, (bytes, bytearray)):
        raise ImageError("got bytes; pass a path (as str or pathlib.Path) or an array "
                         "(decode an image file's bytes with visionfit.io.images.decode_image)")
    _refuse_masked(image)
    try:
        arr = np.asarray(image)
    except (TypeError, ValueError) as exc:
        raise ImageError(f"the image is not an array of numbers: {exc}") from None
    if arr.dtype.kind not in _PIXEL_KINDS:
        raise ImageError(f"image dtype {arr.dtype} is not supported; use bool, integer or float")
    if arr.ndim not in (2, 3):
        raise ImageError(f"an image must have shape (H, W) or (H, W, C), got {arr.shape}")
    if arr.ndim == 3 and arr.shape[2] not in (1, 2, 3, 4):
        raise ImageError(f"an image needs 1, 2 (gray+alpha), 3 (RGB) or 4 (RGBA) channels, "
                         f"got shape {arr.shape}")
    if arr.size == 0:
        raise ImageError(f"the image is empty (shape {arr.shape})")
    height, width = arr.shape[:2]
    if height * width > max_pixels:
        raise ImageError(f"the image is {width}x{height} pixels ({height * width:,}), over the limit of "
                         f"{max_pixels:,} pixels; pass a larger max_pixels to use it")
    return arr


def _refuse_masked(image) -> None:
    """An :class:`ImageError` for a masked array with masked pixels: their values would be used."""
    if np.ma.isMaskedArray(image) and np.ma.getmaskarray(image).any():
        masked = int(np.ma.getmaskarray(image).sum())
        raise ImageError(f"the image is a masked array with {masked:,} masked values, and detection has no use "
                         "for a mask (their values would count as pixels); fill them first "
                         "(image.filled(value))")


def _luma(arr: np.ndarray) -> np.ndarray:
    """The gray channel in float64: the first of gray(+alpha), the weighted sum of RGB(A);
    alpha ignored."""
    if arr.ndim == 2:
        return arr.astype(np.float64)
    if arr.shape[2] in (1, 2):
        return arr[:, :, 0].astype(np.float64)
    with np.errstate(invalid="ignore", over="ignore"):     # +inf and -inf make NaN: rejected after
        return arr[:, :, :3].astype(np.float64) @ RGB_WEIGHTS.astype(np.float64)


def _gray_range(arr: np.ndarray) -> tuple[float, float, np.ndarray | None]:
    """The smallest and largest gray value, and the float64 luma of an RGB(A) image that
    fits in one row chunk (else None: it is not kept, to bound memory); an
    :class:`ImageError` for NaN or infinity."""
    luma = None
    if arr.ndim == 2 or arr.shape[2] in (1, 2):
        plane = arr if arr.ndim == 2 else arr[:, :, 0]
        lo, hi = float(plane.min()), float(plane.max())
    else:
        chunks = row_blocks(arr.shape[0], arr.shape[1], _CHUNK_PIXELS)
        lumas = map(_luma, (arr[rows] for rows in chunks))
        if len(chunks) == 1:
            luma = next(lumas)
            lumas = [luma]
        ranges = [(float(g.min()), float(g.max())) for g in lumas]
        lo, hi = min(r[0] for r in ranges), max(r[1] for r in ranges)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        _reject_non_finite(arr)
    return lo, hi, luma


def _rounding_spread(dtype: np.dtype, lo: float, hi: float) -> float:
    """The spread of a float image's values below which it is taken as constant: four
    units in the last place of its largest magnitude (0 for integer images)."""
    if not np.issubdtype(dtype, np.floating):
        return 0.0
    return 4.0 * float(np.finfo(dtype).eps) * max(abs(lo), abs(hi))


def _reject_non_finite(arr: np.ndarray):
    finite = np.isfinite(arr)
    if finite.all():
        raise ImageError("the gray values of this image overflow (channel values near the float64 limit, "
                         "about 1.8e308); scale it down")
    if not finite.any():
        raise ImageError("the image has no finite values (all NaN or infinite)")
    raise ImageError(f"the image contains {int((~finite).sum())} NaN or infinite values; "
                     "replace them (e.g. with numpy.nan_to_num) before detecting")


def to_rgb8(image) -> np.ndarray:
    """A displayable 8-bit RGB copy of a gray, RGB or RGBA image of any numeric dtype.

    uint8 images are kept; uint16 is divided by 257; bool maps to 0/255; other integer
    and float images are stretched from their smallest to their largest finite value
    (over the whole float range: the span is computed in halves when it would overflow),
    with +inf drawn as the brightest value and -inf and NaN as the darkest.

    Raises
    ------
    DrawError
        For a wrong shape or dtype, or an image with no finite pixel.

    Examples
    --------
    >>> import numpy as np
    >>> to_rgb8(np.array([[-1e308, 1e308]]))[0, :, 0].tolist()
    [0, 255]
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
    elif img.dtype.kind in _PIXEL_KINDS:
        out = _stretched_to_uint8(img)
    else:
        raise DrawError(f"cannot draw on an image of dtype {img.dtype}: use bool, integer or float pixels")
    if out.ndim == 2 or out.shape[2] == 1:
        return cv2.cvtColor(out.reshape(out.shape[0], out.shape[1]), cv2.COLOR_GRAY2RGB)
    if out.shape[2] == 4:
        return cv2.cvtColor(out, cv2.COLOR_RGBA2RGB)
    return out.copy()


def _stretched_to_uint8(img: np.ndarray) -> np.ndarray:
    """Values stretched from the finite minimum (0) to the finite maximum (255); +inf is
    255, -inf and NaN are 0."""
    f = img.astype(np.float64)
    finite = np.isfinite(f)
    if not finite.any():
        raise DrawError("cannot draw on an image with no finite pixel")
    lo, hi = float(f[finite].min()), float(f[finite].max())
    if hi == lo:
        scaled = np.zeros(f.shape)
    else:
        half = not math.isfinite(hi - lo)    # e.g. -1e308 .. 1e308: work in halves
        shift, span = (lo / 2, hi / 2 - lo / 2) if half else (lo, hi - lo)
        scaled = np.where(finite, ((f / 2 if half else f) - shift) / span * 255.0, 0.0)
    scaled[f == np.inf] = 255.0
    return np.round(scaled).astype(np.uint8)


def save_image(path, image) -> None:
    """Write an RGB (or gray) image in the format its extension names, whole or not at all.

    PNG (``.png``), JPEG (``.jpg``, ``.jpeg``), TIFF (``.tif``, ``.tiff``) or BMP (``.bmp``);
    the image is converted by :func:`to_rgb8`. The file is encoded in memory and written
    through :func:`visionfit.io.files.write_bytes`, so any file name the operating system
    accepts works and a failed write (a full disk, Ctrl-C) leaves no partial file.

    Raises
    ------
    DrawError
        For another extension, an image that cannot be drawn or encoded, or a write that
        fails (the message says why: no such folder, permission denied, disk full, ...).
    """
    try:
        path = path_text(path)
    except OSError as exc:
        raise DrawError(f"cannot write the image: {describe_os_error(exc)}") from None
    ext = os.path.splitext(path)[1].lower()
    if ext not in WRITABLE_EXTENSIONS:
        raise DrawError(f"{path}: cannot write {ext or 'a file without an extension'}; the image formats are "
                        f"{', '.join(WRITABLE_EXTENSIONS)}")
    img = to_rgb8(image)
    try:
        ok, encoded = cv2.imencode(ext, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    except cv2.error as exc:
        raise DrawError(f"{path}: cannot encode the image as {WRITABLE_EXTENSIONS[ext]} ({_cv2_reason(exc)})") from None
    if not ok:
        raise DrawError(f"{path}: cannot encode the image as {WRITABLE_EXTENSIONS[ext]}")
    try:
        write_bytes(path, encoded.tobytes())
    except OSError as exc:
        raise DrawError(f"{path}: cannot write the image ({describe_os_error(exc)})") from None

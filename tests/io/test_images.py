"""Image files read and written: any file name, formats by extension, size limits before
decoding, unreadable files, EXIF orientation, and the conversions for drawing."""

from __future__ import annotations

import errno
import io
import os
import struct
import subprocess
import sys
import time
import zlib

import cv2
import numpy as np
import pytest

import visionfit as vf
from tests.conftest import ROOT
from visionfit.errors import DrawError, ImageError, ParameterError
from visionfit.io import files as io_files
from visionfit.io import images
from visionfit.io.image_header import read_header
from visionfit.io.images import DEFAULT_MAX_PIXELS, read_image, save_image, to_gray, to_rgb8


def png_claiming(width: int, height: int) -> bytes:
    """A small PNG whose header claims ``width`` x ``height`` 8-bit gray pixels, with a tiny
    compressed IDAT of zeros (decoding it would need width x height bytes)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 4096))
            + chunk(b"IEND", b""))


def colour_image() -> np.ndarray:
    img = np.zeros((12, 16, 3), np.uint8)
    img[..., 0] = 255          # red, in RGB order
    img[4:8, 5:11] = (10, 200, 30)
    return img


# --- writing -----------------------------------------------------------------------------
def test_a_file_name_that_is_not_utf8_is_written_and_read(tmp_path):
    # cv2.imwrite killed the process (segmentation fault) on such a name: run it in a child
    code = ("import sys, numpy as np, visionfit as vf\n"
            "name = sys.argv[1].encode() + b'/out\\xff.png'\n"
            "path = name.decode(sys.getfilesystemencoding(), 'surrogateescape')\n"
            "img = np.zeros((8, 9, 3), np.uint8); img[..., 0] = 255\n"
            "vf.save_image(path, img)\n"
            "back = vf.read_image(path)\n"
            "assert back.shape == (8, 9, 3) and back[0, 0].tolist() == [255, 0, 0], back[0, 0]\n")
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path)], check=False, capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, (done.returncode, done.stderr)
    assert os.listdir(os.fsencode(tmp_path)) == [b"out\xff.png"]


@pytest.mark.parametrize("ext, magic", [(".png", b"\x89PNG"), (".jpg", b"\xff\xd8\xff"), (".jpeg", b"\xff\xd8\xff"),
                                        (".tif", b"II*\x00"), (".tiff", b"II*\x00"), (".bmp", b"BM"),
                                        (".PNG", b"\x89PNG")])
def test_save_image_writes_the_format_the_extension_names(tmp_path, ext, magic):
    path = tmp_path / f"out{ext}"
    save_image(path, colour_image())
    assert path.read_bytes().startswith(magic)
    error = np.abs(read_image(path).astype(int) - colour_image())
    if ext.lower() in (".jpg", ".jpeg"):    # lossy, colour subsampled: only the flat corner is exact-ish
        assert error[:3, :3].max() <= 10
    else:
        assert error.max() == 0


@pytest.mark.parametrize("name", ["out.gif", "out.webp", "out", "out.png.txt"])
def test_save_image_refuses_other_extensions_naming_the_accepted_ones(tmp_path, name):
    with pytest.raises(DrawError) as info:
        save_image(tmp_path / name, colour_image())
    for ext in (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp"):
        assert ext in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_is_reported_and_leaves_no_partial_file(tmp_path, monkeypatch):
    path = tmp_path / "out.png"
    path.write_bytes(b"the previous file")

    def disk_full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(io_files.os, "fsync", disk_full)
    with pytest.raises(DrawError, match="disk is full") as info:
        save_image(path, colour_image())
    assert "folder exist" not in str(info.value)
    assert path.read_bytes() == b"the previous file"
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]


def test_a_missing_folder_is_reported(tmp_path):
    with pytest.raises(DrawError, match="cannot write the image .no such file or folder"):
        save_image(tmp_path / "missing" / "out.png", colour_image())


# --- size limits -------------------------------------------------------------------------
@pytest.mark.parametrize("side", [20000, 30000, 32768])
def test_a_decompression_bomb_is_refused_from_its_header(tmp_path, side):
    path = tmp_path / "bomb.png"
    path.write_bytes(png_claiming(side, side))
    assert path.stat().st_size < 2000
    start = time.perf_counter()
    with pytest.raises(ImageError, match=f"{side}x{side} pixels") as info:
        read_image(path)
    assert f"{DEFAULT_MAX_PIXELS:,}" in str(info.value) and "max_pixels" in str(info.value)
    with pytest.raises(ImageError, match=f"{side}x{side}"):
        vf.detect(path)
    assert time.perf_counter() - start < 5       # refused without decoding (it took 47 s)


def test_max_pixels_sets_the_limit_for_files_and_arrays(tmp_path):
    path = tmp_path / "small.png"
    save_image(path, colour_image())                     # 16 x 12 = 192 pixels
    assert read_image(path, max_pixels=192).shape == (12, 16, 3)
    with pytest.raises(ImageError, match="16x12"):
        read_image(path, max_pixels=191)
    assert to_gray(np.zeros((12, 16)), max_pixels=192).shape == (12, 16)
    with pytest.raises(ImageError, match="16x12"):
        to_gray(np.zeros((12, 16)), max_pixels=191)
    for bad in (0, -5, 2.5, True, "100", None):
        with pytest.raises(ParameterError, match="max_pixels"):
            read_image(path, max_pixels=bad)


def test_the_limit_also_holds_for_formats_pillow_cannot_read(tmp_path):
    ok, data = cv2.imencode(".hdr", np.ones((10, 20, 3), np.float32))   # Radiance HDR: OpenCV only
    assert ok and read_header(data.tobytes()) is None
    path = tmp_path / "image.hdr"
    path.write_bytes(data.tobytes())
    assert read_image(path).shape == (10, 20, 3)
    with pytest.raises(ImageError, match="20x10"):
        read_image(path, max_pixels=199)


def test_the_header_gives_the_size_without_decoding():
    header = read_header(png_claiming(20000, 20000))
    assert (header.width, header.height, header.format, header.pixels) == (20000, 20000, "PNG", 400_000_000)


# --- unreadable files --------------------------------------------------------------------
def test_permission_denied_is_an_image_error_that_says_so(tmp_path, monkeypatch):
    path = tmp_path / "locked.png"
    save_image(path, colour_image())

    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(images, "open", denied, raising=False)     # tests run as root: chmod would not do
    with pytest.raises(ImageError, match="permission denied"):
        read_image(path)


def bad_file(folder, kind):
    """A path in ``folder`` that is not a readable image, of the given kind."""
    if kind == "folder":
        return folder
    if kind == "missing":
        return folder / "missing.png"
    path = folder / f"{kind}.png"
    if kind == "truncated":
        save_image(path, np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8))
        path.write_bytes(path.read_bytes()[:400])
    else:
        path.write_bytes({"empty": b"", "text": b"this is not an image", "tiny": b"BM"}[kind])
    return path


@pytest.mark.parametrize("kind, message", [("folder", "not a file"), ("missing", "not found"),
                                           ("empty", "the file is empty"), ("truncated", "cannot read"),
                                           ("text", "cannot read"), ("tiny", "cannot read")])
def test_bad_files_are_image_errors(tmp_path, kind, message):
    with pytest.raises(ImageError, match=message):
        read_image(bad_file(tmp_path, kind))


@pytest.mark.parametrize("name, message", [("x" * 300 + ".png", "the file name is too long"),
                                           ("a\0b.png", "contains a NUL character")])
def test_a_file_name_the_system_refuses_is_an_image_error(tmp_path, name, message):
    # os.stat raised OSError (ENAMETOOLONG) or ValueError (embedded null byte) through read_image
    for read in (read_image, vf.detect, to_gray):
        with pytest.raises(ImageError, match=message):
            read(str(tmp_path / name))


def test_a_named_pipe_is_refused_without_waiting_for_a_writer(tmp_path):
    pipe = tmp_path / "pipe.png"
    os.mkfifo(pipe)
    code = f"from visionfit.io.images import read_image\ntry:\n    read_image({str(pipe)!r})\nexcept Exception as e: print(e)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert "not a file" in done.stdout


def test_a_bytes_path_is_read_like_a_str_path(tmp_path):
    path = tmp_path / "img.png"
    save_image(path, colour_image())
    assert np.array_equal(read_image(os.fsencode(path)), read_image(path))


@pytest.mark.parametrize("path, words", [(None, "expected a file name"), ("", "an empty file name"),
                                         ("a\0b.png", "NUL character")])
def test_saving_to_no_file_name_is_a_draw_error(path, words):
    # a TypeError of os.fspath, or a ValueError (embedded null byte) from the write
    with pytest.raises(DrawError, match=words):
        save_image(path, colour_image())


def test_save_image_takes_a_bytes_path(tmp_path):
    # it said "cannot write b'.png'"
    save_image(os.fsencode(tmp_path / "b.png"), colour_image())
    assert np.array_equal(read_image(tmp_path / "b.png"), colour_image())


@pytest.mark.parametrize("bad", [None, 3, ["img.png"]])
def test_read_image_of_no_path_is_an_image_error(bad):
    with pytest.raises(ImageError, match="expected the path of an image file"):
        read_image(bad)


# --- EXIF orientation --------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["JPEG", "PNG"])
@pytest.mark.parametrize("orientation", range(1, 9))
def test_exif_orientation_is_applied_as_opencv_does(tmp_path, fmt, orientation):
    from PIL import Image

    pixels = np.zeros((6, 10, 3), np.uint8)
    pixels[:3, :4] = (250, 20, 20)                       # a red corner tells the turns apart
    picture = Image.fromarray(pixels)
    exif = picture.getexif()
    exif[0x0112] = orientation
    buffer = io.BytesIO()
    picture.save(buffer, fmt, exif=exif)
    path = tmp_path / f"oriented.{fmt.lower()}"
    path.write_bytes(buffer.getvalue())
    expected = cv2.imread(str(path))[:, :, ::-1]
    got = read_image(path)
    assert got.shape == expected.shape and np.array_equal(got, expected)


# --- conversions for drawing -------------------------------------------------------------
def test_to_rgb8_spans_the_whole_float_range():
    out = to_rgb8(np.array([[-1e308, -0.5e308, 0.0, 0.5e308, 1e308]]))[0, :, 0]
    assert out.tolist() == [0, 64, 128, 191, 255]
    out = to_rgb8(np.array([[-np.inf, 0.0, np.nan, 1.0, np.inf]]))[0, :, 0]
    assert out.tolist() == [0, 0, 0, 255, 255]
    assert to_rgb8(np.array([[-np.finfo(float).max, np.finfo(float).max]]))[0, :, 0].tolist() == [0, 255]


def test_render_of_a_huge_float_range_is_not_black():
    out = vf.render(np.linspace(-1.0, 1.0, 40 * 40).reshape(40, 40) * 1e308, [])
    assert out[0, 0].tolist() == [0, 0, 0] and out[-1, -1].tolist() == [255, 255, 255]


def test_to_rgb8_refuses_what_it_cannot_draw():
    for bad in (np.ones((4, 4), complex), np.array([[None, 1]], dtype=object), np.full((4, 4), np.nan),
                np.ones((4, 4), "m8[s]"), np.ones((4, 4), "M8[s]")):     # numpy counts timedelta64 an integer
        with pytest.raises(DrawError):
            to_rgb8(bad)


def test_a_file_of_fewer_bytes_than_any_header_is_no_header():
    for data in (b"B", b"BM", b"\x89P", b"II*"):
        assert read_header(data) is None


def test_writing_through_a_link_replaces_the_linked_file_and_keeps_the_link(tmp_path):
    real = tmp_path / "real.png"
    save_image(real, np.zeros((4, 4), np.uint8))
    link = tmp_path / "link.png"
    link.symlink_to(real)
    save_image(link, np.full((6, 6), 255, np.uint8))
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert read_image(real).shape[:2] == (6, 6)


def test_a_target_that_is_not_a_regular_file_is_written_in_place():
    io_files.write_text("/dev/null", "nothing to keep")
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_decode_image_reads_bytes_as_read_image_reads_the_file(tmp_path):
    from visionfit.io.images import decode_image

    path = tmp_path / "rgb.png"
    save_image(path, np.random.default_rng(1).integers(0, 255, (9, 7, 3), dtype=np.uint8))
    np.testing.assert_array_equal(decode_image(path.read_bytes(), "upload.png"), read_image(path))
    with pytest.raises(ImageError, match="upload.png.*too short"):
        decode_image(b"\x89P", "upload.png")
    with pytest.raises(ImageError, match="upload.png.*over the limit"):
        decode_image(path.read_bytes(), "upload.png", max_pixels=62)
    for wrong in (None, "rgb.png", 5, np.zeros(4, np.uint8)):
        with pytest.raises(ImageError, match="expected the file's bytes"):
            decode_image(wrong, "upload.png")

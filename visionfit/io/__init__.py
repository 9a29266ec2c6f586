"""Input and output: images and point files read and written, the shipped samples,
and plain-text tables.

Images are read through ``cv2.imdecode`` (after their header is checked against a
pixel limit) and written through ``cv2.imencode`` (RGB order in memory); point files
in the study's format or as plain text/CSV; every file is written whole or not at all.

Rooms it may import: none (only the base modules ``errors`` and ``_arrays``).
"""

from .images import DEFAULT_MAX_PIXELS, decode_image, read_image, save_image, to_gray, to_rgb8
from .point_files import load_points, parse_points, save_points
from .samples import sample_path, sample_points_path, samples_dir

__all__ = ["DEFAULT_MAX_PIXELS", "decode_image", "load_points", "parse_points", "read_image", "sample_path", "sample_points_path",
           "samples_dir", "save_image", "save_points", "to_gray", "to_rgb8"]

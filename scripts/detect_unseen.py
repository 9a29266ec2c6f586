"""visionfit.detect beside EdgeDrawing on pictures it was never tuned on, for a person to judge.

The pictures are OpenCV's sample data as Debian's opencv-doc package installs it
(/usr/share/doc/opencv-doc/examples/data; none of them is in the benchmark or in samples/)
and scikit-image's bundled pictures that the benchmark does not use (``skimage:NAME``;
``data.binary_blobs`` with a fixed seed), some also rescaled (``NAME@FACTOR``, bilinear).
For each one the script draws visionfit's detections (numbered, with scores) and
EdgeDrawing's ellipses (magenta) side by side in one PNG and prints how many each reports;
which of them are ellipses is for the person looking to say (the README's table is such a
judgement). With the OpenCV contrib build for the peer (without it only visionfit runs):

    python scripts/detect_unseen.py                       # writes /tmp/visionfit-unseen/*.png
    python scripts/detect_unseen.py --out DIR messi5.jpg skimage:retina box.png@2
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np
from bench_detect_peers import PEER, detectors

import visionfit

DATA = Path("/usr/share/doc/opencv-doc/examples/data")
PICTURES = ("ellipses.jpg", "detect_blob.png", "messi5.jpg", "fruits.jpg", "orange.jpg", "apple.jpg",
            "basketball1.png", "board.jpg", "sudoku.png", "HappyFish.jpg", "pic1.png", "pic3.png",
            "pic5.png", "left01.jpg", "notes.png", "baboon.jpg", "starry_night.jpg",
            # the wider look: more of OpenCV's pictures, scikit-image's unused ones, some rescaled
            "aero1.jpg", "aero3.jpg", "box.png", "box_in_scene.png", "butterfly.jpg", "cards.png",
            "chessboard.png", "chicky_512.png", "home.jpg", "graf1.png", "leuvenA.jpg", "left.jpg",
            "licenseplate_motion.jpg", "opencv-logo.png", "pca_test1.jpg", "pic2.png", "pic4.png", "pic6.png",
            "LinuxLogo.jpg", "WindowsLogo.jpg", "rubberwhale1.png", "squirrel_cls.jpg", "Blender_Suzanne1.jpg",
            "gradient.png", "imageTextN.png", "text_defocus.jpg", "digits.png", "ml.png", "aloeL.jpg",
            "skimage:clock", "skimage:cell", "skimage:retina", "skimage:horse", "skimage:logo", "skimage:text",
            "skimage:checkerboard", "skimage:binary_blobs", "skimage:microaneurysms", "skimage:rocket",
            "skimage:cat", "skimage:camera", "skimage:moon", "skimage:page", "skimage:hubble_deep_field",
            "skimage:immunohistochemistry", "skimage:colorwheel", "skimage:shepp_logan_phantom",
            "skimage:clock@0.5", "skimage:clock@2", "skimage:cell@0.5", "skimage:cell@2",
            "skimage:shepp_logan_phantom@0.5", "skimage:shepp_logan_phantom@2", "skimage:cat@0.5", "skimage:cat@2",
            "opencv-logo.png@0.5", "opencv-logo.png@2", "skimage:horse@2", "skimage:camera@2", "box.png@2",
            "left.jpg@2", "skimage:retina@0.5", "skimage:text@2", "LinuxLogo.jpg@2")


def load(spec: str, data_dir: Path) -> np.ndarray:
    """The picture a name stands for: a file of the sample data, ``skimage:NAME`` (RGBA made
    RGB, booleans and 0..1 floats 8-bit), either with ``@FACTOR`` for a bilinear rescale."""
    name, _, factor = spec.partition("@")
    if name.startswith("skimage:"):
        from skimage import data

        loader = getattr(data, name.split(":", 1)[1])
        image = loader(rng=1) if loader is data.binary_blobs else loader()
        image = image[..., :3] if image.ndim == 3 and image.shape[2] == 4 else image
        if image.dtype == bool or image.dtype.kind == "f":          # binary_blobs; shepp_logan_phantom in 0..1
            image = np.rint(np.clip(image, 0, 1) * 255).astype(np.uint8)
    else:
        image = visionfit.read_image(data_dir / name)
    if factor:
        h, w = image.shape[:2]
        f = float(factor)
        image = cv2.resize(image, (round(w * f), round(h * f)), interpolation=cv2.INTER_LINEAR)
    return image


def spec_error(spec: str, data_dir: Path) -> str | None:
    """What is wrong with a picture's name (a file of ``data_dir``, ``skimage:NAME``, either with
    ``@FACTOR``), or None."""
    name, at, factor = spec.partition("@")
    try:
        scale = float(factor) if at else 1.0
    except ValueError:
        scale = math.nan
    if not (math.isfinite(scale) and scale > 0):
        return f"{spec}: the factor after @ must be a positive number"
    if name.startswith("skimage:"):
        from skimage import data

        if not callable(getattr(data, name.split(":", 1)[1], None)):
            return f"{spec}: scikit-image has no picture {name.split(':', 1)[1]!r}"
    elif not (data_dir / name).is_file():
        return f"{spec}: no such picture in {data_dir}"
    return None


def stem(spec: str) -> str:
    """A file name for a picture's drawing: ``skimage:cat@2`` -> ``skimage_cat_x2``."""
    name, _, factor = spec.partition("@")
    return Path(name.replace(":", "_")).stem + (f"_x{factor}" if factor else "")


def side_by_side(image: np.ndarray, found, peer_found) -> np.ndarray:
    """visionfit's drawing (left) and the peer's ellipses in magenta (right), one RGB image."""
    ours = visionfit.render(image, found, centers=True)
    theirs = visionfit.render(image, [], centers=False)
    for e in peer_found:
        center = tuple(int(v) for v in np.rint(e.center))
        axes = tuple(max(1, int(v)) for v in np.rint(e.semi_axes))
        cv2.ellipse(theirs, center, axes, float(np.degrees(e.angle)), 0, 360, (255, 0, 255), 1, cv2.LINE_AA)
    gap = np.full((ours.shape[0], 8, 3), 255, np.uint8)
    return np.hstack([ours, gap, theirs])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pictures", nargs="*", default=list(PICTURES),
                        help="file names in the sample data, skimage:NAME, either with @FACTOR")
    parser.add_argument("--data", type=Path, default=DATA, help="where the pictures are")
    parser.add_argument("--out", type=Path, default=Path("/tmp/visionfit-unseen"))
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        print(f"detect_unseen: {args.data} is missing (apt-get install opencv-doc)", file=sys.stderr)
        return 2
    wrong = [e for e in (spec_error(spec, args.data) for spec in args.pictures) if e]
    if wrong:
        print(f"detect_unseen: {wrong[0]}", file=sys.stderr)
        return 2
    peer = detectors(only=[PEER]).get(PEER)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"| picture | size | visionfit | {PEER if peer else '(no peer)'} |\n|---|---|---:|---:|")
    for name in args.pictures:
        try:
            image = load(name, args.data)
        except visionfit.VisionfitError as error:        # a file that is there but no image
            print(f"detect_unseen: {name}: {error}", file=sys.stderr)
            return 2
        found = visionfit.detect(image)
        peer_found = peer(image) if peer else []
        visionfit.save_image(args.out / f"{stem(name)}.png", side_by_side(image, found, peer_found))
        print(f"| {name} | {image.shape[1]}x{image.shape[0]} | {len(found)} | {len(peer_found) if peer else '-'} |")
    print(f"drawings in {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

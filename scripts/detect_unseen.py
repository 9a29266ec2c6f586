"""visionfit.detect beside EdgeDrawing on OpenCV sample pictures it was never tuned on, for a person to judge.

The pictures are OpenCV's sample data as Debian's opencv-doc package installs it
(/usr/share/doc/opencv-doc/examples/data; none of them is in the benchmark or in samples/).
For each one the script draws visionfit's detections (numbered, with scores) and
EdgeDrawing's ellipses (magenta) side by side in one PNG and prints how many each reports;
which of them are ellipses is for the person looking to say (the README's table is such a
judgement). With the OpenCV contrib build for the peer (without it only visionfit runs):

    python scripts/detect_unseen.py                       # writes /tmp/visionfit-unseen/*.png
    python scripts/detect_unseen.py --out DIR messi5.jpg ellipses.jpg
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
from bench_detect_peers import PEER, detectors

import visionfit

DATA = Path("/usr/share/doc/opencv-doc/examples/data")
PICTURES = ("ellipses.jpg", "detect_blob.png", "messi5.jpg", "fruits.jpg", "orange.jpg", "apple.jpg",
            "basketball1.png", "board.jpg", "sudoku.png", "HappyFish.jpg", "pic1.png", "pic3.png",
            "pic5.png", "left01.jpg", "notes.png", "baboon.jpg", "starry_night.jpg")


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
    parser.add_argument("pictures", nargs="*", default=list(PICTURES), help="file names in the sample data")
    parser.add_argument("--data", type=Path, default=DATA, help="where the pictures are")
    parser.add_argument("--out", type=Path, default=Path("/tmp/visionfit-unseen"))
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        print(f"detect_unseen: {args.data} is missing (apt-get install opencv-doc)", file=sys.stderr)
        return 2
    peer = detectors(only=[PEER]).get(PEER)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"| picture | size | visionfit | {PEER if peer else '(no peer)'} |\n|---|---|---:|---:|")
    for name in args.pictures:
        image = visionfit.read_image(args.data / name)
        found = visionfit.detect(image)
        peer_found = peer(image) if peer else []
        visionfit.save_image(args.out / f"{Path(name).stem}.png", side_by_side(image, found, peer_found))
        print(f"| {name} | {image.shape[1]}x{image.shape[0]} | {len(found)} | {len(peer_found) if peer else '-'} |")
    print(f"drawings in {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

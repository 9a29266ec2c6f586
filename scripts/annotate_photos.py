"""Make the ground truth of the photographs in samples/photos/ (used by scripts/bench_detect.py).

Independent of visionfit's detector and fitters (scikit-image and OpenCV only):

1. A rough ellipse per object, placed by hand (values read off the image on a pixel grid;
   the lists below).
2. Edge points: Canny edges (scikit-image, hysteresis on the gradient magnitude) of the
   gray image (or of the channel ``EDGE_CHANNEL`` names for the picture), kept where they lie
   in a band around the current ellipse and where the image gradient is within 35 degrees of
   the ellipse's normal and points the way most of them do (an edge of the object's outline,
   not a texture edge crossing it), and not in a sector of the outline marked hidden by hand
   (``skip``).
3. An ellipse fit to those points (skimage EllipseModel), repeated six times with the band
   narrowed (never widened) to 4 robust standard deviations of the orthogonal residuals (at
   least 1.5 px) around the last fit.

Each photograph gets ``samples/photos/<name>.json`` (its ellipses, how many edge points
carried each, the RMS orthogonal residual, the source and licence of the picture) and an
overlay ``scripts/results/photos/<name>.png`` (rough ellipse in red, the fit in green, the
edge points used in yellow; magenta: an ignored ellipse, one too faint or cut off by the frame to
annotate, where a detection counts neither as found nor as false), checked by eye. OpenCV's sample
pictures (from Debian's opencv-doc package) are copied into samples/photos/; scikit-image's are
loaded from the installed scikit-image by the benchmark (``"loader"`` in the JSON).

Run: python scripts/annotate_photos.py [name ...]
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial import cKDTree
from skimage import data, feature
from skimage.measure import EllipseModel

ROOT = Path(__file__).resolve().parent.parent
PHOTOS = ROOT / "samples" / "photos"
OVERLAYS = ROOT / "scripts" / "results" / "photos"
OPENCV_DATA = Path("/usr/share/doc/opencv-doc/examples/data")
OPENCV_LICENCE = ("OpenCV sample data (samples/data of the OpenCV sources, as shipped by Debian's opencv-doc "
                  "package, /usr/share/doc/opencv-doc/examples/data): Apache-2.0 AND BSD-3-Clause, per the "
                  "package's copyright file (Files: *).")


def rough(cx, cy, a, b, deg=0.0, name="", ignore=False, skip=None, band=None):
    """A hand-placed ellipse; ``ignore``: a real ellipse too faint or cut off to annotate, where a
    detection counts neither as found nor as false; ``skip``: (from, to) degrees, seen from the rough
    centre (0 = right, 90 = down), where the outline is hidden and no edge point is used; ``band``: the
    first band's half-width in px, narrower than the default for an outline with another edge close by."""
    return {"name": name, "center": (cx, cy), "axes": (a, b), "angle_deg": deg, "ignore": ignore, "skip": skip,
            "band": band}


#: name -> (where the picture comes from, licence, Canny sigma, rough ellipses, note)
SOURCES = {
    "smarties": ("opencv:smarties.png", OPENCV_LICENCE, 2.0, [
        rough(376, 80, 27, 27, 0, "blue, top right"), rough(268, 116, 27, 27, 0, "green, top"),
        rough(205, 211, 27, 27, 0, "orange, middle"),
        rough(288, 212, 26, 26, 0, "red, middle"), rough(347, 238, 27, 27, 0, "blue, middle right"),
        rough(33, 228, 27, 27, 0, "red, left"), rough(98, 258, 27, 27, 0, "red, left of the brown one"),
        rough(152, 271, 27, 27, 0, "brown"), rough(219, 305, 28, 28, 0, "red, bottom middle"),
        rough(296, 320, 28, 28, 0, "blue, bottom"), rough(134, 327, 27, 27, 0, "orange, bottom left"),
        rough(387, 170, 27, 27, 0, "green, cut by the right edge", ignore=True),
        rough(7, 355, 27, 27, 0, "green, cut by the bottom left corner", ignore=True),
        rough(79, 363, 27, 27, 0, "brown, cut by the bottom edge", ignore=True),
    ], "The sweets wholly inside the picture (the three cut by its edges are ignored)."),
    "stuff": ("opencv:stuff.jpg", OPENCV_LICENCE, 2.0, [
        rough(396, 186, 58, 57, 0, "white disc"), rough(209, 306, 19, 17, 0, "coin"),
        rough(229, 57, 37, 35, 0, "black cap"),
    ], "A desk seen from above: the white disc, the coin and the black cap's outline."),
    "blox": ("opencv:blox.jpg", OPENCV_LICENCE, 2.0, [],
             "Wooden blocks: straight edges and flat faces, no ellipse (every detection is a false one)."),
    "building": ("opencv:building.jpg", OPENCV_LICENCE, 2.0, [],
                 "A building: straight edges and windows, no ellipse (every detection is a false one)."),
    "coffee": ("skimage:coffee", "scikit-image data: CC0 by the photographer (Rachel Michetti).", 2.0, [
        rough(290, 113, 117, 95, 6, "cup rim, outer edge"),
        rough(277, 215, 201, 170, 0, "saucer, outer edge", ignore=True),
        rough(290, 120, 106, 85, 6, "cup rim, inner edge", ignore=True),
        rough(290, 152, 88, 52, 5, "coffee surface", ignore=True),
    ], ("The outer edge of the cup's rim. Ignored: the saucer (its lip shows two edges, and the outer "
       "one turns from darker to lighter than the table along the shadow), the rim's faint inner edge "
       "and the coffee's surface.")),
    "motorcycle": ("skimage:stereo_motorcycle", ("scikit-image data (Middlebury 2014 stereo benchmark, "
                   "downsampled); no licence stated in scikit-image."), 2.0, [
        rough(201.5, 321, 57, 56.5, 0, "rear wheel rim"), rough(594, 369, 72, 58, 60, "front wheel rim"),
        rough(199, 322, 79, 77, 90, "rear tyre", ignore=True), rough(596, 366, 88, 76, 60, "front tyre", ignore=True),
        rough(580, 382, 47, 40, 60, "front brake disc", ignore=True),
        rough(537, 155, 30, 27, 0, "headlight", ignore=True), rough(355, 330, 37, 35, 0, "engine cover", ignore=True),
    ], ("The metal rims of the two wheels (left image of the stereo pair). Ignored: the tyres (their "
       "outlines are partly hidden and not planar curves), the brake disc, the headlight, the engine cover.")),
    "logo": ("opencv:opencv-logo.png", OPENCV_LICENCE, 2.0, [
        rough(297.5, 143.5, 143.5, 143.5, 0, "red ring, outer edge"), rough(297.5, 143.5, 57.5, 57.5, 0, "red ring, inner edge"),
        rough(144, 414, 144, 144, 0, "green ring, outer edge"), rough(143.5, 414, 57.5, 57.5, 0, "green ring, inner edge"),
        rough(456, 414.5, 144, 144, 0, "blue ring, outer edge"), rough(457, 414, 57, 57, 0, "blue ring, inner edge"),
    ], ("OpenCV's logo: three thick rings, each cut open by a wedge; each ring's outer and inner edge is an "
        "ellipse (the red one touches the top of the picture, the blue one its right side).")),
    "blobs": ("opencv:detect_blob.png", OPENCV_LICENCE, 1.0, [
        rough(65, 68, 23, 23, 0, "disc, top left"), rough(181, 61, 16, 16, 0, "small disc, top"),
        rough(133, 157.5, 53, 51.5, 0, "pale disc"), rough(63, 238, 30, 30, 0, "disc, left"),
        rough(231, 216, 23, 23, 0, "ring, outer edge"), rough(228.5, 216, 17.7, 14, 0, "ring, inner edge"),
        rough(112, 363, 98, 29, 90, "blue upright ellipse"), rough(270.5, 287, 104.5, 15, 0, "flat ellipse"),
        rough(214, 567, 51, 49, 0, "shaded disc"),
        rough(404.5, 475.5, 15, 15, 0, "cluster: top"), rough(484.5, 487.5, 15, 15, 0, "cluster: top right"),
        rough(473, 522, 15, 15, 0, "cluster: right"), rough(437.5, 616, 15, 15, 0, "cluster: bottom right"),
        rough(375, 624, 15, 15, 0, "cluster: bottom left"),
        *[rough(x, y, 15, 15, 0, "cluster: overlapped", ignore=True) for x, y in (
            (445, 480), (461, 480), (362.5, 517), (363, 541), (465, 567), (444.5, 563.5), (412, 605.5),
            (366.5, 601), (374, 578), (412.5, 585.5), (404, 552.5), (421, 549), (415, 500), (391, 510),
            (445, 514), (415, 522))],
        rough(322, 703, 67, 15, 0, "ellipse behind the bars", ignore=True),
    ], ("OpenCV's blob-detection test picture: the discs, ellipses and the ring standing alone (the ring's "
        "outer and inner edge), and the cluster's circles whose outline is mostly visible. Ignored: the "
        "cluster's heavily overlapped circles and the ellipse half hidden behind the bars at the bottom.")),
    "dots": ("opencv:pic1.png", OPENCV_LICENCE, 1.0, [
        rough(108, 44.3, 6.5, 6.5, 0, "dot 1"), rough(83.3, 61.2, 6.5, 6.5, 0, "dot 2"),
        rough(155.5, 54.3, 6.5, 6.5, 0, "dot 3"), rough(126.3, 79.2, 6.5, 6.5, 0, "dot 4"),
        rough(184.2, 76.3, 6.5, 6.5, 0, "dot 5"), rough(151.5, 89.2, 6.5, 6.5, 0, "dot 6"),
        rough(96.3, 104, 6.5, 6.5, 0, "dot 7"),
    ], "Seven small white dots on a black rectangle (the other shapes have straight or irregular outlines)."),
    "messi": ("opencv:messi5.jpg", OPENCV_LICENCE, 2.0, [
        rough(362.5, 314, 24.5, 24, 0, "football", skip=(45, 135)),
    ], ("A footballer: the ball (edges of CIELAB's a* channel, yellow against green; none used on its "
                "lower side, where it meets its shadow).")),
    "robot": ("opencv:ml.png", OPENCV_LICENCE, 1.0, [
        rough(82, 126.5, 8, 8, 0, "left pupil", band=2.5), rough(127.4, 127.8, 7.8, 7.7, 0, "right pupil", band=2.5),
        rough(81.8, 126, 13.4, 12.4, 0, "left eye's thin ring", ignore=True),
        rough(127.9, 127.5, 14, 12.7, 0, "right eye's thin ring", ignore=True),
    ], ("A drawn robot: the dark pupils of its eyes (a narrow first band: the ring round each is 4-5 px "
        "away). Ignored: the thin gray ring round each pupil (a line "
        "1-2 px wide, whose two edges are too close to annotate apart).")),
    "coins": ("skimage:coins", "scikit-image data: no known copyright restrictions (Brooklyn Museum).", 2.0,
              "coins", "The 24 coins (rough ellipses: samples/coins_ground_truth.json)."),
}


def lab_a(image):
    """CIELAB's green-red axis: a yellow ball on green grass, whose gray outline fades by its dark panels."""
    return cv2.cvtColor(image, cv2.COLOR_RGB2LAB)[:, :, 1]


#: pictures whose outlines are edges of another channel than gray (name -> the channel)
EDGE_CHANNEL = {"messi": lab_a}


def load(source: str) -> np.ndarray:
    """The picture as RGB (or gray) uint8."""
    kind, name = source.split(":", 1)
    if kind == "skimage":
        image = getattr(data, name)()
        return image[0] if isinstance(image, tuple) else image    # a stereo pair: its left image
    image = cv2.imread(str(OPENCV_DATA / name), cv2.IMREAD_COLOR)
    if image is None:
        raise SystemExit(f"annotate_photos: {OPENCV_DATA / name} is missing (apt-get install opencv-doc)")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def to_gray(image):
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image


class Fit:
    """An ellipse as skimage's EllipseModel parameters (xc, yc, a, b, theta)."""

    def __init__(self, xc, yc, a, b, theta):
        self.params = (float(xc), float(yc), float(a), float(b), float(theta))

    @classmethod
    def from_rough(cls, r):
        return cls(*r["center"], *r["axes"], math.radians(r["angle_deg"]))

    def points(self, n=360):
        xc, yc, a, b, t = self.params
        s = np.linspace(0, 2 * math.pi, n, endpoint=False)
        return np.column_stack([xc + a * np.cos(s) * math.cos(t) - b * np.sin(s) * math.sin(t),
                                yc + a * np.cos(s) * math.sin(t) + b * np.sin(s) * math.cos(t)])

    def distances(self, pts):
        """Signed distance (positive outside) of points, to the nearest of 4,000 points on the ellipse."""
        xc, yc, a, b, t = self.params
        c, s = math.cos(t), math.sin(t)
        dx, dy = pts[:, 0] - xc, pts[:, 1] - yc
        u, v = (dx * c + dy * s) / a, (-dx * s + dy * c) / b
        dist, _ = cKDTree(self.points(4000)).query(pts)
        return dist * np.sign(u * u + v * v - 1)

    def normals(self, pts):
        """Unit normals of the ellipse's level sets at points (the gradient of u^2 + v^2)."""
        xc, yc, a, b, t = self.params
        c, s = math.cos(t), math.sin(t)
        dx, dy = pts[:, 0] - xc, pts[:, 1] - yc
        u, v = (dx * c + dy * s) / a, (-dx * s + dy * c) / b
        gx, gy = u / a * c - v / b * s, u / a * s + v / b * c
        n = np.column_stack([gx, gy])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)

    def as_dict(self):
        xc, yc, a, b, t = self.params
        if b > a:
            a, b, t = b, a, t + math.pi / 2
        return {"center": [round(xc, 4), round(yc, 4)], "semi_axes": [round(a, 4), round(b, 4)],
                "angle": round(t % math.pi, 6)}


def edge_points(gray, sigma):
    """Canny edge pixels and the image gradient there."""
    # hysteresis between the 80th and 92nd percentiles of the gradient magnitude: strong outlines
    edges = feature.canny(gray.astype(float), sigma=sigma, low_threshold=0.8, high_threshold=0.92, use_quantiles=True)
    smooth = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), sigma)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    ys, xs = np.nonzero(edges)
    g = np.column_stack([gx[ys, xs], gy[ys, xs]])
    return np.column_stack([xs, ys]).astype(float), g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)


def snap(points, gradients, rough_fit: Fit, band0, skip=None):
    """Robust geometric fit of the outline's edge points around a rough ellipse (none in ``skip``)."""
    fit, band = rough_fit, band0
    near = np.abs(points[:, 0] - fit.params[0]) < fit.params[2] + fit.params[3] + band
    near &= np.abs(points[:, 1] - fit.params[1]) < fit.params[2] + fit.params[3] + band
    if skip:
        seen = np.degrees(np.arctan2(points[:, 1] - fit.params[1], points[:, 0] - fit.params[0])) % 360
        near &= ~((seen - skip[0]) % 360 <= (skip[1] - skip[0]) % 360)
    points, gradients = points[near], gradients[near]
    keep = np.zeros(len(points), bool)
    for _ in range(6):
        d = fit.distances(points)
        aligned = np.abs(np.sum(fit.normals(points) * gradients, axis=1)) >= math.cos(math.radians(35))
        keep = (np.abs(d) <= band) & aligned
        polarity = np.sign(np.sum(fit.normals(points) * gradients, axis=1))
        keep &= polarity == np.sign(np.sum(polarity[keep]))    # the outline's own side: bright inside, or dark
        if keep.sum() < 12:
            raise SystemExit(f"annotate_photos: only {keep.sum()} edge points near {rough_fit.params}")
        model = EllipseModel.from_estimate(points[keep])
        if not model:
            raise SystemExit(f"annotate_photos: no ellipse through the edge points near {rough_fit.params}")
        fit = Fit(*model.center, *model.axis_lengths, model.theta)
        residual = fit.distances(points[keep])
        band = min(band, max(1.5, 4 * 1.4826 * float(np.median(np.abs(residual)))))   # never wider
    residual = fit.distances(points[keep])
    return fit, points[keep], float(np.sqrt(np.mean(residual ** 2)))


def rough_list(spec):
    if spec == "coins":
        truth = json.loads((ROOT / "samples" / "coins_ground_truth.json").read_text())["ellipses"]
        return [rough(*e["center"], *e["semi_axes"], math.degrees(e["angle"]), e["name"]) for e in truth]
    return spec


def annotate(name):
    source, licence, sigma, spec, note = SOURCES[name]
    image = load(source)
    gray = to_gray(image)
    points, gradients = edge_points(EDGE_CHANNEL.get(name, to_gray)(image), sigma)
    entries, used, ignored = [], [], []
    for r in rough_list(spec):
        start = Fit.from_rough(r)
        if r.get("ignore"):
            ignored.append({"name": r["name"], **start.as_dict()})
            used.append((start, None, np.zeros((0, 2))))
            continue
        fit, pts, rms = snap(points, gradients, start, band0=r.get("band") or max(4.0, 0.06 * min(r["axes"])),
                             skip=r.get("skip"))
        entries.append({"name": r["name"], **fit.as_dict(), "edge_points": len(pts), "rms_residual_px": round(rms, 3)})
        used.append((start, fit, pts))
    target = _store(name, source, image)
    meta = {"note": note + " Made by scripts/annotate_photos.py: hand-placed rough ellipses snapped to Canny "
                    "edge points by a robust geometric fit; checked by eye on the overlay.",
            "source": source, "licence": licence, "image_shape": list(gray.shape), "ellipses": entries,
            "ignore": ignored, **target}
    (PHOTOS / f"{name}.json").write_text(json.dumps(meta, indent=1) + "\n")
    _overlay(image, used, OVERLAYS / f"{name}.png")
    print(f"{name}: {len(entries)} ellipses, " + ", ".join(f"{e['rms_residual_px']:.2f}" for e in entries))


def _store(name, source, image):
    """Copy an OpenCV sample picture into samples/photos/, or say how to load a scikit-image one."""
    kind, file = source.split(":", 1)
    if kind == "skimage":         # scikit-image ships it: loaded from there, not copied
        return {"loader": source}
    shutil.copyfile(OPENCV_DATA / file, PHOTOS / file)
    return {"image": file}


def _overlay(image, used, path, zoom=2):
    rgb = image if image.ndim == 3 else np.dstack([image] * 3)
    out = cv2.resize(np.ascontiguousarray(rgb[:, :, ::-1]), None, fx=zoom, fy=zoom, interpolation=cv2.INTER_CUBIC)
    for k, (start, fit, pts) in enumerate(used):
        for p in pts:
            out[min(out.shape[0] - 1, int(zoom * p[1] + zoom / 2)), min(out.shape[1] - 1, int(zoom * p[0] + zoom / 2))] = (0, 255, 255)
        for f, colour in ((start, (0, 0, 255) if fit else (255, 0, 255)), (fit, (0, 255, 0))):
            if f is None:
                continue
            curve = np.round((f.points(720) + 0.5) * zoom * 16).astype(np.int32)
            cv2.polylines(out, [curve], True, colour, 1, cv2.LINE_AA, shift=4)
        cx, cy = (fit or start).params[:2]
        cv2.putText(out, str(k), (int(zoom * cx) - 6, int(zoom * cy) + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 0), 2)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), out)


def main(names=None):
    PHOTOS.mkdir(parents=True, exist_ok=True)
    for name in names or SOURCES:
        annotate(name)


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])

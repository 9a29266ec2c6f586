"""The studio's documented limits on what a request may carry.

Requests beyond them get a 4xx JSON error that names the limit.
"""

#: Largest request body (an uploaded point file or image), bytes.
MAX_UPLOAD_BYTES = 25 * 1024 * 1024

#: Most points in one request (a point set sent for fitting, transforming or saving).
MAX_POINTS = 20_000

#: Most points :func:`visionfit.ellipse_points` may generate in one request.
MAX_GENERATED = 5_000

#: Largest image accepted, in pixels (width times height).
MAX_IMAGE_PIXELS = 40_000_000

#: Images kept in memory at once; opening one more forgets the oldest.
MAX_IMAGES = 8

#: Largest side of the preview an image is shown with (coordinates stay in full-resolution pixels).
PREVIEW_SIDE = 1600

#: Largest absolute coordinate or transform parameter accepted.
MAX_COORDINATE = 1e12

#: Experiment runs whose figures stay available.
MAX_EXPERIMENT_RUNS = 4


def as_dict() -> dict:
    """The limits by name, as the session endpoint reports them."""
    return {"max_upload_bytes": MAX_UPLOAD_BYTES, "max_points": MAX_POINTS, "max_generated": MAX_GENERATED,
            "max_image_pixels": MAX_IMAGE_PIXELS, "max_images": MAX_IMAGES, "preview_side": PREVIEW_SIDE,
            "max_coordinate": MAX_COORDINATE}

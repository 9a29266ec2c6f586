"""Routes for images: open one, detect its ellipses, cross-check a detection, export the drawing."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import cv2
from fastapi import APIRouter, File, HTTPException, Request, UploadFile
from fastapi.responses import Response

from ..cross_check import crosscheck
from ..detection.pipeline import detect
from ..detection.summary import detection_summary
from ..drawing.render import render
from ..errors import DrawError
from ..io.images import to_rgb8
from ..io.json_values import finite
from .models import (
    CrossCheckResponse,
    DetectRequest,
    DetectResponse,
    ImageInfo,
    RenderRequest,
)
from .state import read_limited_image

router = APIRouter(prefix="/api/images")


def _stored(request: Request, image_id: str):
    try:
        return request.app.state.studio.images.get(image_id)
    except KeyError:
        raise HTTPException(404, f"no image {image_id!r} in this studio (it may have been closed; open it again)") \
            from None


def png_bytes(rgb) -> bytes:
    """An 8-bit RGB image encoded as PNG."""
    ok, data = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise DrawError("cannot encode the image as PNG")
    return data.tobytes()


def _png(data: bytes, filename: str | None = None) -> Response:
    headers = {"Content-Disposition": f'attachment; filename="{filename}"'} if filename else {}
    return Response(data, media_type="image/png", headers=headers)


@router.post("", response_model=ImageInfo)
async def open_image(request: Request, file: Annotated[UploadFile, File()]):
    """Open an uploaded image (any format OpenCV reads), up to the pixel limit."""
    name = Path(file.filename or "image").name
    pixels = read_limited_image(await file.read(), name)
    return request.app.state.studio.images.add(name, pixels).info()


@router.get("/{image_id}/preview.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
def preview(request: Request, image_id: str):
    """The image as an 8-bit RGB PNG, scaled down to the preview size."""
    image = _stored(request, image_id)
    rgb = to_rgb8(image.pixels)
    width, height = image.preview_size()
    if (width, height) != (image.width, image.height):
        rgb = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
    return _png(png_bytes(rgb))


def detection_json(detection, index: int) -> dict:
    """One detection in the command line's JSON format, with its supporting points."""
    return finite(detection_summary(detection, index, with_points=True))


def _detections(image, parameters: dict) -> list:
    if image.detections is None or image.parameters != parameters:
        image.detections, image.parameters = detect(image.pixels, **parameters), parameters
    return image.detections


@router.post("/{image_id}/detect", response_model=DetectResponse)
def detect_image(request: Request, image_id: str, body: DetectRequest):
    """Run :func:`visionfit.detect` with the given parameters; coordinates in full-resolution pixels."""
    image = _stored(request, image_id)
    found = _detections(image, body.parameters())
    return {"image": image.name, "width": image.width, "height": image.height,
            "detections": [detection_json(d, i) for i, d in enumerate(found)]}


@router.get("/{image_id}/detections/{index}/crosscheck", response_model=CrossCheckResponse)
def crosscheck_detection(request: Request, image_id: str, index: int, reference: str = "geometric"):
    """Cross-check one detection of the last ``detect`` run from its supporting points."""
    image = _stored(request, image_id)
    found = image.detections or []
    if not 0 <= index < len(found):
        raise HTTPException(404, f"no detection {index} in the last detection run of this image "
                                 f"({len(found)} found)")
    return finite(crosscheck(found[index].points, reference=reference).to_dict())


def _rgb(color: str | None):
    return None if color is None else tuple(int(color[i:i + 2], 16) for i in (1, 3, 5))


@router.post("/{image_id}/annotated.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
def annotated(request: Request, image_id: str, body: RenderRequest):
    """The image at full resolution with its detections drawn (centres marked, ids and scores)."""
    image = _stored(request, image_id)
    parameters = DetectRequest(**body.model_dump(include=set(DetectRequest.model_fields))).parameters()
    drawn = render(image.pixels, _detections(image, parameters), centers=True, points=body.show_points,
                   color=_rgb(body.color))
    return _png(png_bytes(drawn), f"{Path(image.name).stem}_detections.png")

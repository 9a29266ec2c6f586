"""Fuzzing the API from its served OpenAPI schema (hypothesis): no request makes a 5xx, none
without the token and none for another Host is accepted, and every refusal is JSON."""

from __future__ import annotations

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

#: The experiments are left out: a valid request may run the noise sweep for minutes.
SLOW = {"/api/experiments"}

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=30,
)
FUZZ = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
#: The token and Host checks do not look at the body: a few paths and hosts each are enough.
FEW = settings(FUZZ, max_examples=12)


@pytest.fixture(scope="module")
def anonymous(studio):
    """A client without the token (kept alive between requests)."""
    with httpx.Client(base_url=studio.base, timeout=60) as client:
        yield client


@pytest.fixture(scope="module")
def schema(studio):
    return studio.get("/openapi.json").json()


def _json_posts(schema) -> list[tuple[str, list[str]]]:
    out = []
    for path, operations in schema["paths"].items():
        body = operations.get("post", {}).get("requestBody", {}).get("content", {})
        if "application/json" in body and path not in SLOW:
            ref = body["application/json"]["schema"]["$ref"].rsplit("/", 1)[1]
            out.append((path, list(schema["components"]["schemas"][ref]["properties"])))
    return out


def _fill(path: str, image_id: str) -> str:
    return path.replace("{image_id}", image_id).replace("{index}", "0")


def _check(response) -> None:
    assert response.status_code < 500, response.text
    if response.status_code >= 400:
        assert set(response.json()) == {"error"} and response.json()["error"]


def test_the_schema_has_the_endpoints_the_fuzz_covers(schema):
    paths = {p for p, _ in _json_posts(schema)}
    assert {"/api/fit", "/api/plot", "/api/points/generate", "/api/points/transform", "/api/points/export",
            "/api/images/{image_id}/detect", "/api/images/{image_id}/annotated.png"} <= paths


@FUZZ
@given(data=st.data())
def test_random_bodies_never_make_a_server_error(studio, schema, data):
    image_id = next(f for f in studio.get("/api/session").json()["files"] if f["kind"] == "image")["image"]["id"]
    path, fields = data.draw(st.sampled_from(_json_posts(schema)))
    shaped = st.dictionaries(st.sampled_from(fields), json_values, max_size=len(fields))
    body = data.draw(st.one_of(json_values, shaped))
    _check(studio.post(_fill(path, image_id), json=body))


@FUZZ
@given(points=st.lists(st.tuples(st.floats(-1e13, 1e13, allow_nan=False), st.floats(-1e13, 1e13, allow_nan=False)),
                       max_size=12),
       methods=st.lists(st.sampled_from(["paton", "rosin", "gander", "bookstein", "fitzgibbon", "geometric",
                                         "taubin", "hyper", "sampson", "jeffreys"]), min_size=1, max_size=3),
       crosscheck=st.booleans(), kind=st.sampled_from(["translate", "rotate", "noise", "change_axes"]),
       value=st.floats(-1e13, 1e13, allow_nan=False))
def test_point_sets_of_any_shape_never_make_a_server_error(studio, points, methods, crosscheck, kind, value):
    _check(studio.post("/api/fit", json={"points": points, "methods": methods, "crosscheck": crosscheck}))
    _check(studio.post("/api/points/transform", json={"points": points, "kind": kind, "offset": [value, value],
                                                      "angle": value, "sigma": abs(value)}))
    _check(studio.post("/api/plot", json={"points": points, "methods": methods[:1], "format": "svg"}))


@FEW
@given(path=st.text(alphabet=st.characters(codec="ascii", categories=["L", "N"]), max_size=12),
       method=st.sampled_from(["GET", "POST", "PUT", "DELETE"]))
def test_no_request_without_the_token_is_accepted(anonymous, schema, path, method):
    targets = [_fill(p, path or "x") for p in schema["paths"]] + [f"/api/{path}", "/openapi.json"]
    for target in targets:
        r = anonymous.request(method, target, json={})
        assert r.status_code == 401, (method, target, r.status_code)


@FEW
@given(host=st.from_regex(r"[a-z0-9.-]{1,20}(:[0-9]{1,5})?", fullmatch=True))
def test_no_request_for_another_host_is_accepted(studio, host):
    if host.rsplit(":", 1)[0] in ("127.0.0.1", "localhost"):
        return
    for target in ("/api/session", "/", "/openapi.json", "/static/js/main.js"):
        r = studio.get(target, headers={"Host": host})
        assert r.status_code == 421, (host, target)


@FUZZ
@given(content=st.binary(max_size=3000), name=st.text(max_size=16))
def test_random_uploads_never_make_a_server_error(studio, content, name):
    for path in ("/api/points/parse", "/api/images"):
        _check(studio.post(path, files={"file": (name, content)}))


def test_upload_names_with_odd_characters_are_harmless(studio):
    for name in ("a.\x00png", "../../x.png", ".png", "é.PNG", "x." + "p" * 300):
        for path in ("/api/points/parse", "/api/images"):
            _check(studio.post(path, files={"file": (name, b"\x89PNG\r\n\x1a\nbroken")}))

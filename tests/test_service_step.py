"""``POST /v1/blocks/from-step``: STEP files the project writes become mesh blocks the structure endpoints
take; garbage, truncated and oversized uploads are one clear 4xx line."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from jigless.samples.blocks import block, write_step
from test_service import TOKEN, Server, settings

STEP = {"Content-Type": "application/step"}
BODY_LIMIT = 2**20


@pytest.fixture(scope="module")
def http(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    s = Server(settings(tmp_path_factory.mktemp("bridge-step"), max_body_bytes=BODY_LIMIT))
    with httpx.Client(base_url=s.url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=60) as c:
        yield c
    s.stop()


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    d = tmp_path_factory.mktemp("step")
    return {name: write_step(block(name), d / f"{name}.step").read_bytes() for name in ("sl", "module")}


def test_a_block_the_project_writes_comes_back_as_a_compas_mesh_block(
    http: httpx.Client, files: dict[str, bytes]
) -> None:
    from compas.datastructures import Mesh
    from compas.geometry import Frame

    r = http.post("/v1/blocks/from-step", content=files["module"], headers=STEP)
    assert r.status_code == 200, r.text
    out = r.json()
    (part,) = out["parts"]
    assert out["file_units"] == "mm" and out["structure"]["units"] == "mm"
    assert part["vertices"] == 8 and part["faces"] == 12 and not part["hull"]  # a brick: 8 welded corners
    assert part["hull_fill"] == pytest.approx(1.0)
    (b,) = out["structure"]["blocks"]
    mesh = Mesh.__from_data__(b["mesh"])  # what a Grasshopper script does with it
    assert mesh.number_of_vertices() == 8 and mesh.number_of_faces() == 12
    xyz = [mesh.vertex_coordinates(v) for v in mesh.vertices()]
    # the 3×2×1-cell module of 25 mm cells, each exposed face inset by 0.5 mm, about its frame
    for axis, half in enumerate((37.0, 24.5, 12.0)):
        assert {round(p[axis], 6) for p in xyz} == {-half, half}
    assert Frame.__from_data__(b["frame"]).point.z == pytest.approx(0.0, abs=1e-9)  # where the file has it
    metres = http.post("/v1/blocks/from-step?units=m", content=files["module"], headers=STEP).json()
    vertex = metres["structure"]["blocks"][0]["mesh"]["vertex"]["0"]
    assert abs(vertex["x"]) == pytest.approx(0.037) and metres["structure"]["units"] == "m"


def test_the_returned_structure_goes_straight_to_check(http: httpx.Client, files: dict[str, bytes]) -> None:
    r = http.post("/v1/blocks/from-step?on_table=true", content=files["module"], headers=STEP).json()
    assert r["structure"]["blocks"][0]["frame"]["point"][2] == pytest.approx(12.0)  # lifted onto the table
    check = http.post("/v1/structures/check", json={"structure": r["structure"]})
    assert check.status_code == 200, check.text
    assert check.json()["stable"] and check.json()["blocks"][0]["supports"] == [-1]
    sl = http.post("/v1/blocks/from-step", content=files["sl"], headers=STEP).json()
    (part,) = sl["parts"]
    assert 0.5 < part["hull_fill"] < 0.8  # the SL-block is concave: the simulator collides its hull
    assert part["density_kg_m3"] == pytest.approx(1200.0)  # the material library's default


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (b"\x00\xffgarbage" * 100, "the uploaded file: not a STEP file (no ISO-10303-21 header)"),
        (b"", "the uploaded file: empty file"),
        (b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=FOO();\n", "truncated STEP file"),
        (
            b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=CARTESIAN_POINT('',(NaN,0.,0.));\nENDSEC;\n"
            b"END-ISO-10303-21;\n",
            "not a finite number: NaN on line 5",
        ),
        (
            b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=FOO();\nENDSEC;\nEND-ISO-10303-21;\n",
            "malformed STEP file",
        ),
    ],
)
def test_garbage_is_one_clear_422_line(http: httpx.Client, body: bytes, message: str) -> None:
    r = http.post("/v1/blocks/from-step", content=body, headers=STEP)
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert set(r.json()) == {"error"} and message in error and "\n" not in error, error
    assert "/tmp" not in error and "jigless-step-" not in error  # the server's paths stay private


def test_a_file_from_the_project_with_bytes_flipped_never_breaks_the_service(
    http: httpx.Client, files: dict[str, bytes]
) -> None:
    data = bytearray(files["sl"])
    for i in range(200, len(data) - 200, 97):
        data[i] = (data[i] * 7 + 13) % 256
    r = http.post("/v1/blocks/from-step", content=bytes(data), headers=STEP)
    assert r.status_code in (200, 422), r.text
    assert http.get("/health").status_code == 200


def test_a_fine_tessellation_is_replaced_by_its_hull_and_limits_hold(
    http: httpx.Client, tmp_path: Path
) -> None:
    import cadquery as cq

    plate = cq.Workplane("XY").box(120, 120, 10).faces(">Z").workplane()
    plate = plate.rarray(10, 10, 8, 8).hole(3.0)  # 64 holes: some 8 000 vertices, a hull of 8
    cq.exporters.export(plate, str(tmp_path / "plate.step"), exportType="STEP")
    r = http.post("/v1/blocks/from-step", content=(tmp_path / "plate.step").read_bytes(), headers=STEP)
    assert r.status_code == 200, r.text
    (part,) = r.json()["parts"]
    assert part["hull"] and part["vertices"] == 8 and part["hull_fill"] < 1.0
    ball = cq.Workplane("XY").sphere(50.0)  # its hull is its tessellation: over the limits
    cq.exporters.export(ball, str(tmp_path / "ball.step"), exportType="STEP")
    r = http.post("/v1/blocks/from-step", content=(tmp_path / "ball.step").read_bytes(), headers=STEP)
    assert r.status_code == 422 and "even its convex hull has" in r.json()["error"], r.text


def test_a_misspelt_query_parameter_is_refused_not_ignored(
    http: httpx.Client, files: dict[str, bytes]
) -> None:
    r = http.post("/v1/blocks/from-step?unit=m", content=files["module"], headers=STEP)
    assert r.status_code == 422
    assert r.json() == {"error": "unknown query parameter 'unit' (valid: on_table, units)"}
    assert http.get("/v1/builds?limit=1&x=2").json() == {
        "error": "unknown query parameter 'x' (valid: limit)"
    }


def test_uploads_need_the_token_and_respect_the_body_limit(http: httpx.Client) -> None:
    url = str(http.base_url) + "/v1/blocks/from-step"
    assert httpx.post(url, content=b"ISO-10303-21;", headers=STEP).status_code == 401
    for size in (BODY_LIMIT + 1, 3 * BODY_LIMIT):  # the server drains the rest, so the client reads the 413
        r = http.post("/v1/blocks/from-step", content=b"x" * size, headers=STEP)
        assert r.status_code == 413 and f"limit {BODY_LIMIT} bytes" in r.json()["error"]


def test_a_structure_refers_to_an_upload_by_its_id_in_any_units(
    http: httpx.Client, files: dict[str, bytes]
) -> None:
    """Issue 19: a block that references an uploaded STEP solid settles as the mesh block it stands for."""
    import hashlib

    up = http.post("/v1/blocks/from-step?on_table=true", content=files["module"], headers=STEP).json()
    assert up["upload"] == hashlib.sha256(files["module"]).hexdigest()
    mesh_block = up["structure"]["blocks"][0]
    frame = mesh_block["frame"]
    ref = {"kind": "step", "upload": up["upload"], "solid": 0, "frame": frame}
    by_mesh = http.post("/v1/structures/check", json={"structure": up["structure"]}).json()
    by_ref = http.post("/v1/structures/check", json={"structure": {"units": "mm", "blocks": [ref]}})
    assert by_ref.status_code == 200, by_ref.text
    assert by_ref.json()["blocks"] == by_mesh["blocks"] and by_ref.json()["stable"]
    # the same reference in metres (the upload was in mm): the mesh is scaled to the structure's units
    metres = {**ref, "frame": {**frame, "point": [c / 1000 for c in frame["point"]]}}
    in_m = http.post("/v1/structures/check", json={"structure": {"units": "m", "blocks": [metres]}}).json()
    assert in_m["stable"] and in_m["blocks"][0]["displacement_mm"] == pytest.approx(
        by_mesh["blocks"][0]["displacement_mm"], abs=1e-3
    )
    # two references to one solid, stacked: the plan and the costs take them too
    top = {
        **ref,
        "frame": {**frame, "point": [frame["point"][0], frame["point"][1], frame["point"][2] + 24]},
    }  # (24 mm tall)
    stack = {"units": "mm", "blocks": [ref, top]}
    plan = http.post("/v1/structures/plan", json={"structure": stack})
    assert plan.status_code == 200 and plan.json()["sequence"] == [0, 1], plan.text
    assert http.post("/v1/costs", json={"structure": stack}).json()["stable"]


def test_a_reference_to_an_unknown_upload_or_solid_is_one_422_line(http: httpx.Client) -> None:
    frame = {"point": [0.0, 0.0, 12.0], "xaxis": [1.0, 0.0, 0.0], "yaxis": [0.0, 1.0, 0.0]}
    ref = {"kind": "step", "upload": "0" * 64, "solid": 0, "frame": frame}
    r = http.post("/v1/structures/check", json={"structure": {"blocks": [ref]}})
    assert r.status_code == 422 and "which this service does not hold" in r.json()["error"], r.text
    bad = http.post("/v1/structures/check", json={"structure": {"blocks": [{**ref, "upload": "xyz"}]}})
    assert bad.status_code == 422 and "upload" in bad.json()["error"]
    box = {"kind": "box", "box": {"frame": frame, "xsize": 50.0, "ysize": 50.0, "zsize": 24.0}}
    up = http.post("/v1/blocks/from-step", content=b"", headers=STEP)  # (nothing stored for a bad file)
    assert up.status_code == 422
    known = http.get("/openapi.json").json()
    assert "StepRefBlock" in known["components"]["schemas"]
    assert http.post("/v1/structures/check", json={"structure": {"blocks": [box]}}).status_code == 200


def test_a_reference_past_the_uploads_last_solid_is_refused(
    http: httpx.Client, files: dict[str, bytes]
) -> None:
    up = http.post("/v1/blocks/from-step", content=files["sl"], headers=STEP).json()
    frame = up["structure"]["blocks"][0]["frame"]
    ref = {"kind": "step", "upload": up["upload"], "solid": 1, "frame": frame}
    r = http.post("/v1/structures/check", json={"structure": {"blocks": [ref]}})
    assert r.status_code == 422 and "solid 1 of an upload with 1 solids" in r.json()["error"], r.text


def test_the_upload_store_keeps_the_latest_and_is_bounded() -> None:
    from jigless.service.uploads import Uploads

    store = Uploads(capacity=2)
    for k in ("a", "b", "c"):
        store.put(k, object())  # type: ignore[arg-type]
    assert len(store) == 2 and store.get("a") is None and store.get("c") is not None
    store.get("b")  # used: "c" is now the oldest
    store.put("d", object())  # type: ignore[arg-type]
    assert store.get("c") is None and store.get("b") is not None

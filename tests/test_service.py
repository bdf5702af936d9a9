"""The design-tool bridge, driven over HTTP: a real uvicorn server on a free loopback port, an httpx
client, COMPAS data on the wire (seed 002 §3.2, issue 19's acceptance)."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import sqlite3
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import uvicorn

from jigless.client import Bridge, BridgeError
from jigless.envs.block_place import task_structures
from jigless.pose import Pose
from jigless.service import ServiceSettings, create_app
from jigless.service.store import JobStore
from jigless.sim.structures import goal_in_table_frame

TOKEN = "test-token-" + "x" * 24
BODY_LIMIT = 64 * 1024
DEV_SEED = 11
"""Structures for these tests (a development seed: never a bench's)."""


class Server:
    """``app`` served by uvicorn in a thread on a free loopback port (bound before it starts)."""

    def __init__(self, settings: ServiceSettings) -> None:
        self.app = create_app(settings)
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        self.url = f"http://127.0.0.1:{sock.getsockname()[1]}"
        self.server = uvicorn.Server(uvicorn.Config(self.app, log_level="warning"))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]}, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            assert time.monotonic() < deadline and self.thread.is_alive(), "the server did not start"
            time.sleep(0.02)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(30)


def settings(tmp: Path, **kw: Any) -> ServiceSettings:
    (tmp / "weights").mkdir(exist_ok=True)  # no shipped TD3 policy here, whatever the checkout holds
    base: dict[str, Any] = {"workers": 1, "max_queued": 1, "max_body_bytes": BODY_LIMIT}
    return ServiceSettings(TOKEN, tmp / "jobs.sqlite", weights_dir=tmp / "weights", **(base | kw))


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(settings(tmp_path_factory.mktemp("bridge")))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def http(server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=60) as c:
        yield c


@pytest.fixture(scope="module")
def bridge(server: Server) -> Iterator[Bridge]:
    with Bridge(server.url, TOKEN, timeout=60) as b:
        yield b


# ---- structures --------------------------------------------------------------------------------------
def frame(p: Pose, k: float = 1e3) -> dict[str, list[float]]:
    r = p.rotation
    return {"point": [float(v) * k for v in p.position], "xaxis": list(r[:, 0]), "yaxis": list(r[:, 1])}


def box(x: float, z: float, size: float = 50.0) -> dict[str, Any]:
    """A cube of ``size`` mm centred at (x, 0, z) mm."""
    f = {"point": [x, 0.0, z], "xaxis": [1.0, 0.0, 0.0], "yaxis": [0.0, 1.0, 0.0]}
    return {"kind": "box", "box": {"xsize": size, "ysize": size, "zsize": size, "frame": f}}


def sl_pairs(n: int, spacing_m: float = 0.15) -> dict[str, Any]:
    """``n`` SL-block pairs side by side (8 mm clearance, a placement the gripper can hold), in mm."""
    s = task_structures(1, DEV_SEED)[0]
    b = s.block_model
    pa, pb = goal_in_table_frame(b, b, s.placement)
    blocks = []
    for i in range(n):
        shift = Pose(((i - (n - 1) / 2) * spacing_m, 0.0, 0.0))
        for p in (shift @ pa, shift @ pb):
            blocks.append({"kind": "library", "name": "sl", "clearance": 8.0, "frame": frame(p)})
    return {"units": "mm", "blocks": blocks}


def wait_for(predicate: Any, timeout: float = 60.0, what: str = "condition") -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def idle(server: Server) -> None:
    """Wait until the last build's worker process has exited (it holds its slot until then)."""
    wait_for(lambda: server.app.state.manager.counts() == (0, 0), what="the workers to exit")


# ---- the service ------------------------------------------------------------------------------------
def test_health_needs_no_token_and_the_schema_declares_every_response(server: Server) -> None:
    assert httpx.get(server.url + "/health").json() == {"status": "ok", "version": "0.1.0", "api": "v1"}
    schema = httpx.get(server.url + "/openapi.json").json()
    for path, ops in schema["paths"].items():
        for method, op in ops.items():
            codes = set(op["responses"])
            assert "413" in codes, (method, path)
            if path.startswith("/v1"):
                assert {"401", "422"} <= codes and op["security"] == [{"HTTPBearer": []}], (method, path)
            for code, resp in op["responses"].items():
                if code.startswith("4"):
                    ref = resp["content"]["application/json"]["schema"]["$ref"]
                    assert ref.endswith("/ErrorBody"), (method, path, code)


def test_auth_is_refused_without_or_with_a_wrong_token(server: Server) -> None:
    body = {"structure": {"blocks": [box(0, 25)]}}
    cases = [
        ({}, "missing bearer token"),
        ({"Authorization": "Bearer wrong-token"}, "wrong bearer token"),
        ({"Authorization": f"Basic {TOKEN}"}, "must be 'Bearer <token>'"),
    ]
    for headers, message in cases:
        r = httpx.post(server.url + "/v1/structures/check", json=body, headers=headers)
        assert r.status_code == 401 and message in r.json()["error"], r.text
        assert r.headers["www-authenticate"] == "Bearer"
    assert httpx.get(server.url + "/v1/builds").status_code == 401


def test_stable_and_unstable_structures_are_told_apart(http: httpx.Client) -> None:
    from compas.geometry import Frame

    flat = http.post("/v1/structures/check", json={"structure": {"blocks": [box(0, 25), box(15, 75)]}})
    assert flat.status_code == 200, flat.text
    r = flat.json()
    assert r["stable"] and r["units"] == "mm" and r["thresholds"] == {"move_mm": 0.5, "turn_deg": 1.0}
    assert all(b["displacement_mm"] < 0.5 and b["contacts"] > 0 for b in r["blocks"])
    assert r["blocks"][1]["supports"] == [0] and r["blocks"][0]["supports"] == [-1]
    assert r["margin_mm"] == pytest.approx(10.0, abs=0.1)  # 25 mm half width − 15 mm offset
    settled = Frame.__from_data__(r["blocks"][1]["frame"])  # what Grasshopper does with it
    assert settled.point.z == pytest.approx(75.0, abs=0.5)
    over = http.post("/v1/structures/check", json={"structure": {"blocks": [box(0, 25), box(40, 75)]}}).json()
    assert not over["stable"] and over["blocks"][0]["stable"] and not over["blocks"][1]["stable"]
    assert over["blocks"][1]["displacement_mm"] > 10.0 and over["margin_mm"] < 0
    metres = {"units": "m", "blocks": [box(0, 0.025, 0.05), box(0.04, 0.075, 0.05)]}
    in_m = http.post("/v1/structures/check", json={"structure": metres}).json()  # the same, in metres
    assert not in_m["stable"] and in_m["units"] == "m"
    assert in_m["blocks"][1]["displacement_mm"] == pytest.approx(
        over["blocks"][1]["displacement_mm"], rel=1e-6
    )
    assert in_m["blocks"][1]["frame"]["point"][2] == pytest.approx(
        over["blocks"][1]["frame"]["point"][2] / 1e3
    )


def test_oversized_bodies_are_refused(server: Server) -> None:
    headers = {"Authorization": f"Bearer {TOKEN}", "Content-Type": "application/json"}
    big = b'{"structure": {"blocks": []}, "pad": "' + b"x" * BODY_LIMIT + b'"}'
    r = httpx.post(server.url + "/v1/structures/check", content=big, headers=headers)
    assert r.status_code == 413 and f"limit {BODY_LIMIT} bytes" in r.json()["error"]

    def chunks() -> Iterator[bytes]:  # no Content-Length: the bytes actually read are counted
        for _ in range(8):
            yield b" " * (BODY_LIMIT // 4)

    r = httpx.post(server.url + "/v1/structures/check", content=chunks(), headers=headers)
    assert "content-length" not in r.request.headers
    assert r.status_code == 413 and "too large" in r.json()["error"]
    assert httpx.get(server.url + "/health").status_code == 200


def test_malformed_and_wrong_bodies_get_one_clear_line(http: httpx.Client) -> None:
    def post(content: bytes, kind: str = "application/json") -> httpx.Response:
        return http.post("/v1/structures/check", content=content, headers={"Content-Type": kind})

    cases = [
        (post(b'{"structure": '), "malformed JSON"),
        (post(b"{}", "text/plain"), "Content-Type: application/json"),
        (post(b""), "needs a JSON body"),
        (post(b'{"structure": {"blocks": []}}'), "structure.blocks: List should have at least 1 item"),
        (
            post(json.dumps({"structure": {"blocks": [{"kind": "box"}]}}).encode()),
            "structure.blocks.0.box: Field",
        ),
        (post(json.dumps({"structure": {"blocks": [box(0, math.nan)]}}).encode()), "finite number"),
        (post(json.dumps({"structure": {"blocks": [box(0, 25)]}, "colour": 1}).encode()), "colour: Extra"),
        (post(json.dumps({"structure": {"blocks": [box(0, 25, 0.1)]}}).encode()), "block 0: extents"),
        (post(json.dumps({"structure": {"blocks": [box(2e4, 25)]}}).encode()), "beyond ±10000 mm"),
    ]
    for r, message in cases:
        assert r.status_code == 422, r.text
        body = r.json()
        assert set(body) == {"error"} and message in body["error"] and "\n" not in body["error"], body
    assert http.get("/v1/nowhere").json() == {"error": "no such endpoint: /v1/nowhere"}
    r = post(b"\xff\xfe{")
    assert r.status_code == 400 and r.json() == {"error": "malformed body: not JSON text in UTF-8"}
    r = http.get("/v1/costs")
    assert r.status_code == 405 and r.json() == {"error": "method GET is not allowed on /v1/costs"}
    assert http.request("PUT", "/v1/builds").headers["allow"] == "GET, POST"  # both routes of the path
    r = http.get("/v1/builds/" + "0" * 32)
    assert r.status_code == 404 and r.json()["error"] == f"no build {'0' * 32}"


def test_a_plan_goes_bottom_up_with_reach_flags(bridge: Bridge) -> None:
    tower = {"units": "mm", "blocks": [box(0, 125), box(0, 25), box(0, 75), box(1500, 25)]}
    p = bridge.plan(tower)
    assert p["feasible"] and p["reason"] is None and p["unplaced"] == []
    seq = p["sequence"]
    assert sorted(seq) == [0, 1, 2, 3] and seq.index(1) < seq.index(2) < seq.index(0)  # bottom-up
    assert seq[:2] == [1, 3]  # the lowest ready blocks first (ties by index)
    reach = {s["block"]: s["reachable"] for s in p["steps"]}
    assert reach == {0: True, 1: True, 2: True, 3: False}  # 1.5 m from the area centre: beyond the UR5e
    assert "out of reach" in next(s for s in p["steps"] if s["block"] == 3)["reach_note"]
    unstable = bridge.plan({"blocks": [box(0, 25), box(40, 75)]})
    assert not unstable["feasible"] and unstable["sequence"] == [0] and unstable["unplaced"] == [1]
    assert "unstable" in (unstable["reason"] or "")


def test_costs(bridge: Bridge) -> None:
    c = bridge.costs(sl_pairs(1))
    assert c["stable"] and c["placements"] == 1 and c["build_time_s"] == pytest.approx(6.0)
    assert c["total_displacement_mm"] is not None and c["total_displacement_mm"] < 1.0
    assert c["success_probability"] is None and "no shipped TD3 evaluation record" in c["success_note"]


def test_a_build_with_the_servo_streams_to_completion(bridge: Bridge, http: httpx.Client) -> None:
    job = bridge.build(sl_pairs(1), placer="servo", seed=3)
    assert job["state"] == "queued" and job["steps_total"] == 2 and job["placer"] == "servo"
    events = list(bridge.events(job["id"]))
    assert [e["kind"] for e in events] == ["step", "step", "end"] and [e["id"] for e in events] == [1, 2, 3]
    set_, placed, end = (e["data"] for e in events)
    assert set_["block"] == 0 and set_["support"] == -1 and not set_["simulated"] and set_["placed"]
    assert placed["block"] == 1 and placed["support"] == 0 and placed["simulated"]
    assert math.isfinite(placed["position_error_mm"]) and placed["placed"] == (
        placed["position_error_mm"] < 8.0
    )
    assert placed["sim_time_s"] > 0 and placed["wall_s"] >= set_["wall_s"]
    assert np.allclose(np.linalg.norm(placed["frame"]["xaxis"]), 1.0)
    assert end == {"state": "completed", "steps_done": 2, "placed": 1 + placed["placed"], "error": None}
    status = bridge.status(job["id"])
    assert status["state"] == "completed" and status["steps_done"] == 2 and status["finished"] is not None
    assert [e["id"] for e in bridge.events(job["id"], after=2)] == [3]  # a reconnecting client resumes
    assert job["id"] in [b["id"] for b in bridge.builds()]


def test_builds_the_placer_cannot_do_are_refused(bridge: Bridge) -> None:
    with pytest.raises(BridgeError) as e:
        bridge.build(sl_pairs(1), placer="td3")
    assert e.value.status == 409 and "td3_blockplace.zip" in e.value.message
    with pytest.raises(BridgeError) as e:
        bridge.build({"blocks": [box(0, 25)]})
    assert e.value.status == 422 and "library blocks only" in e.value.message
    off = sl_pairs(1)
    off["blocks"][1]["frame"]["point"][0] += 6.0  # 6 mm off its grid placement
    with pytest.raises(BridgeError) as e:
        bridge.build(off)
    assert e.value.status == 422 and "block 1 on block 0" in e.value.message, e.value.message
    with pytest.raises(BridgeError) as e:
        bridge.build(sl_pairs(1), sequence=[1, 0])
    assert e.value.status == 422 and "block 1 comes before block 0" in e.value.message


def test_a_full_queue_says_429_and_cancel_stops_queued_and_running_builds(
    bridge: Bridge, server: Server
) -> None:
    idle(server)
    running = bridge.build(sl_pairs(4))
    queued = bridge.build(sl_pairs(1))
    with pytest.raises(BridgeError) as e:
        bridge.build(sl_pairs(1))
    assert e.value.status == 429 and "queue is full" in e.value.message
    assert bridge.cancel(queued["id"])["state"] == "cancelled"
    wait_for(lambda: bridge.status(running["id"])["steps_done"] >= 1, what="the first step")
    pid = server.app.state.manager.worker_pid(running["id"])
    assert bridge.cancel(running["id"])["state"] == "cancelled"
    assert not _alive(pid)  # the worker process was terminated
    events = list(bridge.events(running["id"]))
    assert events[-1]["kind"] == "end" and events[-1]["data"]["state"] == "cancelled"
    assert events[-1]["data"]["steps_done"] < 8
    with pytest.raises(BridgeError) as e:
        bridge.cancel(running["id"])
    assert e.value.status == 409 and "already finished (cancelled)" in e.value.message


def test_a_killed_worker_fails_its_job_and_the_service_keeps_serving(bridge: Bridge, server: Server) -> None:
    idle(server)
    job = bridge.build(sl_pairs(4))
    wait_for(lambda: bridge.status(job["id"])["steps_done"] >= 1, what="the first step")
    pid = server.app.state.manager.worker_pid(job["id"])
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    status = wait_for(lambda: (s := bridge.status(job["id"]))["state"] == "failed" and s, what="failure")
    assert status["error"] == "the worker process died (SIGKILL)"
    assert list(bridge.events(job["id"]))[-1]["data"]["state"] == "failed"
    assert bridge.health()["status"] == "ok"
    assert bridge.check({"blocks": [box(0, 25)]})["stable"]


def test_a_restarted_service_lists_old_jobs_and_marks_unfinished_ones_interrupted(
    tmp_path: Path,
) -> None:
    cfg = settings(tmp_path)
    store = JobStore(cfg.db_path)
    store.create("a" * 32, "servo", 2, {})
    store.start("a" * 32, pid=os.getpid())  # a job a crashed service left running
    store.create("b" * 32, "servo", 2, {})  # … and one it left queued
    s = Server(cfg)
    try:
        with Bridge(s.url, TOKEN) as b:
            states = {j["id"]: (j["state"], j["error"]) for j in b.builds()}
            assert set(states.values()) == {("interrupted", "the service stopped before the job finished")}
            assert set(states) == {"a" * 32, "b" * 32}
            (end,) = list(b.events("a" * 32))
            assert end["kind"] == "end" and end["data"]["state"] == "interrupted"
    finally:
        s.stop()
    # an orphaned worker of the old service can neither add events nor overwrite the state
    assert not store.add_event("a" * 32, "step", {}, steps_done=1, placed=1)
    assert not store.finish("a" * 32, "completed", None)
    assert store.get("a" * 32).state == "interrupted"  # type: ignore[union-attr]
    with sqlite3.connect(cfg.db_path) as c:
        assert c.execute("PRAGMA journal_mode").fetchone() == ("wal",)


def test_a_second_service_on_the_same_store_is_refused(server: Server) -> None:
    from jigless.errors import ConfigError
    from jigless.service.jobs import JobManager

    second = JobManager(JobStore(server.app.state.store.path))
    with pytest.raises(ConfigError, match="is in use by another service"):
        second.start()


def test_the_client_imports_nothing_else_of_jigless() -> None:
    import ast

    import jigless.client

    tree = ast.parse(Path(jigless.client.__file__).read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not [m for m in imported if m.startswith("jigless")], imported


def _alive(pid: int | None) -> bool:
    if pid is None:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").exists() and "zombie" not in _proc_state(pid)


def _proc_state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split("\n")[0].lower()
    except (OSError, IndexError):
        return "zombie"


def test_a_build_with_the_shipped_td3_placer_completes(tmp_path: Path) -> None:
    """Issue 19's learned placer: the shipped residual TD3 policy places through the bridge's build."""
    from jigless.service.placers import WEIGHTS_DIR

    assert (WEIGHTS_DIR / "td3_blockplace.zip").is_file()  # shipped (skills/weights.py MAKERS)
    s = Server(
        ServiceSettings(TOKEN, tmp_path / "jobs.sqlite", weights_dir=WEIGHTS_DIR, workers=1, max_queued=1)
    )
    try:
        with Bridge(s.url, TOKEN) as b:
            job = b.build(sl_pairs(1), placer="td3", seed=3)
            assert job["placer"] == "td3"
            events = list(b.events(job["id"]))
            assert events[-1]["kind"] == "end" and events[-1]["data"]["state"] == "completed"
            placed = events[1]["data"]
            assert placed["simulated"] and math.isfinite(placed["position_error_mm"])
            assert b.costs(sl_pairs(1))["success_probability"] is not None
    finally:
        s.stop()

"""Schemathesis against the live bridge (issue 19's acceptance, the short version of ``jigless bench
bridge-fuzz``): a real uvicorn server on a free loopback port, Schemathesis 4 reading its ``/openapi.json``
and sending the schema's examples and some 150 generated requests, schema-valid and schema-violating, with
the bearer token. No response may be a 5xx or one the schema does not declare."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from jigless.bench.bridge_fuzz import TOLERATED, fuzz
from test_service import TOKEN, Server, settings

pytest.importorskip("schemathesis")

CASES = 150
DEV_SEED = 7
"""A development seed (the bench reports on its held-out one)."""


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(settings(tmp_path_factory.mktemp("bridge-fuzz"), max_body_bytes=2**20))
    yield s
    s.stop()


def test_generated_requests_get_no_server_error_and_no_undeclared_response(server: Server) -> None:
    s = fuzz(server.url, TOKEN, CASES, DEV_SEED)
    operations = sum(len(ops) for ops in server.app.openapi()["paths"].values())
    assert s["cases"] >= CASES and s["operations"] == operations
    assert s["server_errors"] == 0, s["examples"]
    assert s["schema_violations"] == 0, s["examples"]
    assert s["transport_errors"] == 0, s["examples"]
    assert s["failures"] == {}, s["examples"]
    # Tolerated: ST202, "schema-valid request rejected". The service refuses with one 422 line what JSON
    # Schema cannot say: zero or parallel frame axes, blocks under 1 mm or beyond 10 m, faces naming
    # vertices a mesh lacks, bytes that are not a STEP file. Any other failure code fails this test.
    assert set(s["tolerated"]) <= set(TOLERATED)
    # Schemathesis's own limit (upstream, also in the bench's runs): in negative mode it cannot always build
    # an invalid array of the structure's discriminated blocks ("Cannot generate an array with 1 demanded
    # elements"); those operations' positive cases still run (below). Any other generation error fails.
    upstream = "Cannot generate an array with 1 demanded elements"
    assert [e for e in s["generation_errors"] if upstream not in e] == [], s["generation_errors"]
    assert all(" negative: " in e for e in s["generation_errors"]), s["generation_errors"]
    assert s["no_inputs"] == ["GET /health negative"]
    every = s["per_endpoint"]
    assert all(v["cases"] > 0 for v in every.values()) and len(every) == s["operations"]
    # the schema's examples reach the simulator: settled, planned and costed structures, a build accepted
    for op in ("POST /v1/structures/check", "POST /v1/structures/plan", "POST /v1/costs"):
        assert every[op]["examples"] > 0 and every[op]["status"].get("200", 0) > 0, (op, every[op])
    assert every["POST /v1/builds"]["status"].get("202", 0) > 0

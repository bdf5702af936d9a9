"""The design-tool bridge (seed 002 §3.2, Figures 6–7): an HTTP/JSON API over the block simulator.

A design tool (Rhino/Grasshopper with COMPAS) sends a structure and gets back where its blocks settle, a
sequence to build it, cost measures for an optimiser, and builds that stream their progress:

* `GET /health`: liveness (no token).
* `POST /v1/structures/check`: settle the structure; per block its settled frame, displacement [mm],
  rotation [°] and contacts; `stable`.
* `POST /v1/structures/plan`: a bottom-up sequence, each step's partial structure stable, and whether the
  UR5e reaches each block.
* `POST /v1/costs`: stability margin, displacements, build time, the TD3 placer's success probability.
* `POST /v1/blocks/from-step`: a STEP file (the raw body) → its solids as COMPAS mesh blocks, and the
  upload's id, by which a structure's ``{"kind": "step"}`` blocks refer to them (``service/uploads.py``).
* `POST /v1/builds`: start a build job (202); `GET /v1/builds` lists the jobs.
* `GET /v1/builds/{id}`: a job's status; `DELETE /v1/builds/{id}` cancels it.
* `GET /v1/builds/{id}/events`: server-sent events, one `step` per step, then `end`.

The schema is at `/openapi.json` (the interactive page at `/docs`); both are public, since they describe
the API and hold no data. Every `/v1` endpoint needs the bearer token (`Authorization: Bearer <token>`,
the token in the service's token file). Every error is `{"error": "<one line>"}`. Geometry is COMPAS data
in the structure's `units` ("mm" by default); mesh blocks collide as the convex hull of their vertices.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Annotated, Any, TypeVar

from fastapi import APIRouter, Body, Depends, FastAPI, Header, HTTPException, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from jigless import __version__
from jigless.service import compute, examples
from jigless.service.auth import bearer_guard
from jigless.service.build import prepare
from jigless.service.convert import to_sim_blocks, unit_m
from jigless.service.docs import install_docs
from jigless.service.http import BodyLimit, SimGate, install_error_handlers, strict_query
from jigless.service.jobs import JobManager
from jigless.service.placers import unavailable
from jigless.service.results import (
    BuildList,
    BuildStatus,
    CheckResponse,
    CostsResponse,
    ErrorBody,
    Health,
    PlanResponse,
)
from jigless.service.schemas import BuildRequest, CheckRequest, CostsRequest, PlanRequest, Units
from jigless.service.settings import ServiceSettings
from jigless.service.step_upload import StepBlocks, blocks_from_step
from jigless.service.store import FINAL_STATES, Job, JobStore
from jigless.service.uploads import Uploads, resolve, upload_id

SSE_POLL_S = 0.1
"""How often an event stream looks for new events [s]."""
SSE_KEEPALIVE_S = 15.0
"""An idle event stream sends a comment this often [s] (so proxies keep it open)."""
JOB_ID = r"^[0-9a-f]{32}$"
"""A job id: 32 hexadecimal digits."""
JobId = Annotated[str, PathParam(pattern=JOB_ID, description="the job id")]
_R = TypeVar("_R", CheckRequest, PlanRequest, CostsRequest)

STEP_MEDIA_TYPES = ("application/step", "model/step", "application/octet-stream")
"""The media types a STEP upload may be declared as (the bytes are checked, whatever it says)."""
_STEP_BODY = {
    "requestBody": {
        "required": True,
        "description": "the STEP file's bytes (AP203, AP214 or AP242), at most the service's body limit",
        "content": {t: {"schema": {"type": "string", "format": "binary"}} for t in STEP_MEDIA_TYPES},
    }
}


class EventStream(StreamingResponse):
    """A ``text/event-stream`` response (server-sent events)."""

    media_type = "text/event-stream"


def _errors(*codes: int, json_content: bool = False) -> dict[int | str, dict[str, Any]]:
    """The error responses ``codes`` for the OpenAPI schema (``json_content``: spelled out as
    ``application/json``, for a route whose own responses are of another media type)."""
    text = {
        400: "the body is not UTF-8 text",
        401: "missing or wrong bearer token",
        404: "no such build",
        409: "the request conflicts with the service's state",
        413: "request body too large",
        422: "invalid request, or a structure the simulator cannot take",
        429: "too busy: retry later",
    }
    if json_content:
        ref = {"schema": {"$ref": "#/components/schemas/ErrorBody"}}
        return {c: {"description": text[c], "content": {"application/json": ref}} for c in codes}
    return {c: {"model": ErrorBody, "description": text[c]} for c in codes}


def _status(job: Job) -> BuildStatus:
    return BuildStatus(
        id=job.id,
        state=job.state,  # type: ignore[arg-type]
        placer=job.placer,  # type: ignore[arg-type]
        created=job.created,
        started=job.started,
        finished=job.finished,
        steps_total=job.steps_total,
        steps_done=job.steps_done,
        placed=job.placed,
        error=job.error,
    )


def create_app(settings: ServiceSettings) -> FastAPI:
    """The bridge's FastAPI application: its job store opened (and earlier unfinished jobs marked
    interrupted) when it starts, its build workers stopped when it stops."""
    store = JobStore(settings.db_path.expanduser())
    manager = JobManager(store, settings.workers, settings.max_queued)
    gate = SimGate(settings.sim_slots, settings.sim_backlog)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        await run_in_threadpool(manager.start)
        try:
            yield
        finally:
            await run_in_threadpool(manager.stop)

    app = FastAPI(
        title="jigless design-tool bridge",
        version=__version__,
        summary="Settle, plan, cost and build block structures in MuJoCo (seed 002 §3.2).",
        description=__doc__,
        lifespan=lifespan,
        dependencies=[Depends(strict_query)],
        docs_url=None,  # (served from local files by install_docs: FastAPI's default needs a CDN)
        redoc_url=None,
    )
    app.state.store, app.state.manager, app.state.settings = store, manager, settings
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    install_error_handlers(app)
    install_docs(app, app.title)

    @app.get("/health", response_model=Health, responses=_errors(413), tags=["service"])
    def health() -> Health:
        """Liveness: answers without a token."""
        return Health(status="ok", version=__version__, api="v1")

    v1 = APIRouter(prefix="/v1", dependencies=[Depends(bearer_guard(settings.token))])

    uploads = Uploads()

    def _resolved(req: _R) -> _R:
        return req.model_copy(update={"structure": resolve(req.structure, uploads)})

    def simulate(fn: Any, *args: Any) -> Any:
        with gate.slot():
            return fn(*args)

    @v1.post(
        "/structures/check",
        response_model=CheckResponse,
        responses=_errors(400, 401, 413, 422, 429),
        tags=["design"],
    )
    def check(req: Annotated[CheckRequest, Body(openapi_examples=examples.CHECK)]) -> CheckResponse:
        """Settle the structure on a table in MuJoCo and report every block (``stable``: each moved less
        than 0.5 mm and turned less than 1°). Mesh blocks collide as their convex hulls."""
        result: CheckResponse = simulate(compute.check, _resolved(req))
        return result

    @v1.post(
        "/structures/plan",
        response_model=PlanResponse,
        responses=_errors(400, 401, 413, 422, 429),
        tags=["design"],
    )
    def plan(req: Annotated[PlanRequest, Body(openapi_examples=examples.PLAN)]) -> PlanResponse:
        """A bottom-up assembly sequence: each block once its supports are placed and the partial structure
        with it settles stably; per step, whether the UR5e reaches a top-down grasp of the block."""
        result: PlanResponse = simulate(compute.plan_structure, _resolved(req))
        return result

    @v1.post(
        "/costs", response_model=CostsResponse, responses=_errors(400, 401, 413, 422, 429), tags=["design"]
    )
    def costs(req: Annotated[CostsRequest, Body(openapi_examples=examples.COSTS)]) -> CostsResponse:
        """Cost measures for an optimiser: stability margin, displacements, build time, success
        probability."""
        result: CostsResponse = simulate(compute.costs, _resolved(req), settings.weights_dir)
        return result

    @v1.post(
        "/blocks/from-step",
        response_model=StepBlocks,
        responses=_errors(400, 401, 413, 422, 429),
        openapi_extra=_STEP_BODY,
        tags=["design"],
    )
    async def from_step(
        request: Request,
        units: Annotated[Units, Query(description="the unit of every length of the answer")] = "mm",
        on_table: Annotated[
            bool, Query(description="move all the solids together so that the lowest lies on z = 0")
        ] = False,
    ) -> StepBlocks:
        """Read a STEP file (sent as the raw body, ``Content-Type: application/step``) and return each of
        its solids as a COMPAS mesh block (its tessellation, at most 5 000 vertices, else its convex
        hull) with a frame at its bounding box's centre: ``structure`` is ready for the structure
        endpoints. The simulator collides every mesh block as its convex hull (``hull_fill`` < 1: the
        part is concave). A file that cannot be read is one 422 line."""
        data = await request.body()
        result: StepBlocks = await run_in_threadpool(simulate, blocks_from_step, data, units, on_table)
        key = upload_id(data)
        uploads.put(key, result)
        return result.model_copy(update={"upload": key})

    @v1.post(
        "/builds",
        status_code=202,
        response_model=BuildStatus,
        responses=_errors(400, 401, 409, 413, 422, 429),
        tags=["construction"],
    )
    def create_build(req: Annotated[BuildRequest, Body(openapi_examples=examples.BUILD)]) -> BuildStatus:
        """Start building a structure of library blocks in simulation. Each step places one block onto its
        support in one episode of ``jigless/BlockPlace-v0`` (the support on the table, the structure's other
        blocks absent); a block that rests on the table is set there. 409 when the placer is unavailable
        (e.g. no shipped TD3 policy), 422 when a pair is not one the placer knows, 429 when the queue is
        full."""
        why = unavailable(req.placer, settings.weights_dir)
        if why is not None:
            raise HTTPException(409, why)
        blocks = to_sim_blocks(req.structure)
        spec = prepare(
            blocks, req.sequence, req.placer, req.seed, unit_m(req.structure.units), settings.weights_dir
        )
        job_id = manager.submit(spec, req.model_dump(mode="json"))
        job = store.get(job_id)
        assert job is not None
        return _status(job)

    @v1.get("/builds", response_model=BuildList, responses=_errors(401, 413, 422), tags=["construction"])
    def list_builds(
        limit: Annotated[int, Query(ge=1, le=1000, description="most jobs listed")] = 100,
    ) -> BuildList:
        """The jobs, newest first (those of earlier runs of the service included)."""
        return BuildList(builds=[_status(j) for j in store.jobs(limit)])

    def job_or_404(job_id: str) -> Job:
        job = store.get(job_id)
        if job is None:
            raise HTTPException(404, f"no build {job_id}")
        return job

    @v1.get(
        "/builds/{job_id}",
        response_model=BuildStatus,
        responses=_errors(401, 404, 413, 422),
        tags=["construction"],
    )
    def get_build(job_id: JobId) -> BuildStatus:
        """A job's status and progress."""
        return _status(job_or_404(job_id))

    @v1.delete(
        "/builds/{job_id}",
        response_model=BuildStatus,
        responses=_errors(401, 404, 409, 413, 422),
        tags=["construction"],
    )
    def cancel_build(job_id: JobId) -> BuildStatus:
        """Cancel a queued or running job (its worker process is terminated); 409 when it had finished."""
        job = job_or_404(job_id)
        if not manager.cancel(job_id):
            job = job_or_404(job_id)
            raise HTTPException(409, f"build {job_id} has already finished ({job.state})")
        return _status(job_or_404(job_id))

    @v1.get(
        "/builds/{job_id}/events",
        response_class=EventStream,
        responses={
            200: {
                "description": "server-sent events: ``event: step`` (data: a StepEvent) per step, then one "
                "``event: end`` (data: an EndEvent); ``id`` is the event's sequence number",
                "content": {"text/event-stream": {"schema": {"type": "string"}}},
            },
            **_errors(401, 404, 413, 422, json_content=True),
        },
        tags=["construction"],
    )
    def build_events(
        job_id: JobId,
        after: Annotated[
            int, Query(ge=0, le=2**31, description="send events after this sequence number")
        ] = 0,
        last_event_id: Annotated[
            str | None, Header(description="as 'after' (the SSE reconnection header)", max_length=12)
        ] = None,
    ) -> EventStream:
        """The job's events as they happen: past ones first, then new ones until the ``end`` event."""
        job_or_404(job_id)
        start = after
        if last_event_id is not None and last_event_id.strip().isdigit():
            start = max(start, int(last_event_id.strip()))
        return EventStream(_events(store, job_id, start))

    app.include_router(v1)
    return app


async def _events(store: JobStore, job_id: str, after: int) -> AsyncIterator[str]:
    seq = after
    idle = 0.0
    while True:
        job = await run_in_threadpool(store.get, job_id)
        events = await run_in_threadpool(store.events, job_id, seq)
        for e in events:
            seq = e.seq
            yield f"id: {e.seq}\nevent: {e.kind}\ndata: {json.dumps(e.data)}\n\n"
            if e.kind == "end":
                return
        if job is None or job.state in FINAL_STATES:
            return  # (its end event was sent before, at or below 'after')
        idle = 0.0 if events else idle + SSE_POLL_S
        if idle >= SSE_KEEPALIVE_S:
            idle = 0.0
            yield ": keep-alive\n\n"
        await asyncio.sleep(SSE_POLL_S)


__all__ = ["create_app"]

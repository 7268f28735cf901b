"""The grasp service: FastAPI routes over a bounded pool of inference workers.

    POST /v1/grasps        image + instruction (+ top_k, heatmap, depth + calibration) -> grasps
    GET  /v1/health        model, encoder, preset, version, pool state
    GET  /v1/examples      the web page's bundled example scenes
    GET  /                 the web page (static/: plain HTML, CSS, JS)
    GET  /openapi.json, /docs

Every failure is ``{"error": {"code", "message"}}`` with a 4xx/5xx status: handlers raise
``ApiError`` and anything unexpected becomes a logged 500 (``server.LastResort``), so no request
can stop the server; malformed HTTP gets the same shape from ``server.http_protocol``. One
deadline, ``--timeout``, covers a request from its headers to its answer: reading the body,
decoding, queueing and inference.
The page's files and example images come from a fixed list read at start-up: no request
names a file on disk.
"""


import asyncio
import json
import logging
import time
from importlib import resources
from typing import Any, Sequence

from .. import __version__
from ..errors import GraspclipError
from . import inference
from .errors import (BAD_REQUEST, GATEWAY_TIMEOUT, REQUEST_TIMEOUT, UNAVAILABLE, UNPROCESSABLE,
                     UNSUPPORTED_MEDIA_TYPE, ApiError, error_body)
from .inputs import build_request, check_size_header, parse_form, parse_json, too_large
from .limits import MAX_CONCURRENT_DECODES, MAX_FORM_FIELDS, MAX_FORM_FILES, ServeLimits
from .poses import build_calibration, poses_available
from .pool import PoolFull, WorkerPool
from .schema import REQUEST_BODY, ErrorResponse, Example, GraspsResponse, HealthResponse
from .server import LastResort

log = logging.getLogger("graspclip.serve")

JSON_TYPE, MULTIPART_TYPE = "application/json", "multipart/form-data"
PAGE = "index.html"
ASSETS = {"app.js": "text/javascript", "style.css": "text/css"}
EXAMPLES_MANIFEST = "examples/examples.json"
RETRY_AFTER_S = 1  # what a 503 tells the client to wait
STATUS_CODES = {404: "not_found", 405: "method_not_allowed", 413: "request_too_large", 415: "unsupported_media_type"}
ERRORS = {code: {"model": ErrorResponse} for code in (400, 408, 413, 415, 422, 501, 503, 504)}
CLOSE = {"Connection": "close"}  # after a 408 the rest of the body may still be on its way


def _static_files() -> tuple[dict[str, bytes], list[dict], dict[str, bytes]]:
    """The page, its assets, and the example manifest + images, read once."""
    folder = resources.files("graspclip.serve") / "static"
    try:
        files = {name: (folder / name).read_bytes() for name in (PAGE, *ASSETS)}
        manifest = json.loads((folder / EXAMPLES_MANIFEST).read_text(encoding="utf-8"))
        images = {e["file"]: (folder / "examples" / e["file"]).read_bytes() for e in manifest}
    except (OSError, ValueError, KeyError) as exc:
        raise GraspclipError(f"the service's web page is missing from this installation ({exc}); "
                             "reinstall graspclip") from None
    return files, manifest, images


async def read_capped(request, limits: ServeLimits) -> bytes:
    """The body, refused as soon as it passes the cap (chunked uploads have no Content-Length)."""
    chunks, total = [], 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > limits.max_request_bytes:
            raise too_large(limits)
        chunks.append(chunk)
    return b"".join(chunks)


async def parse_body(request, limits: ServeLimits):
    from starlette.exceptions import HTTPException
    from starlette.requests import Request

    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media not in (JSON_TYPE, MULTIPART_TYPE):
        raise ApiError(UNSUPPORTED_MEDIA_TYPE, "unsupported_media_type",
                       f"send {MULTIPART_TYPE} (an image file part) or {JSON_TYPE} (image_b64), "
                       f"not {media or 'a body without Content-Type'}")
    check_size_header(request.headers, limits)
    body = await read_capped(request, limits)
    if media == JSON_TYPE:
        return parse_json(body)

    async def replay():  # Starlette's form parser reads a stream: give it the capped body
        return {"type": "http.request", "body": body, "more_body": False}

    try:
        form = await Request(request.scope, replay).form(max_files=MAX_FORM_FILES, max_fields=MAX_FORM_FIELDS)
    except HTTPException as exc:  # Starlette's MultiPartException, as a 400
        raise ApiError(BAD_REQUEST, "invalid_multipart", f"the multipart body is malformed ({exc.detail})") from None
    try:
        return await parse_form(form)
    finally:
        await form.close()


def create_app(models: Sequence[Any], limits: ServeLimits | None = None, threads_per_worker: int = 1,
               look: Any = None):
    """The ASGI app serving ``models`` (one per worker, see ``inference.load_models``); ``look``: the
    models' second look (``SecondLook``), which then reranks every answer."""
    try:
        from fastapi import FastAPI, Request
        from fastapi.exceptions import RequestValidationError
        from fastapi.responses import HTMLResponse, JSONResponse, Response
        from starlette.concurrency import run_in_threadpool
        from starlette.exceptions import HTTPException as StarletteHTTPException
        from starlette.requests import ClientDisconnect
    except ImportError:
        raise GraspclipError("`graspclip serve` needs FastAPI and uvicorn: pip install 'graspclip[serve]'") from None

    limits = limits or ServeLimits()
    files, manifest, example_images = _static_files()
    config = models[0].config
    pool = WorkerPool(models, limits.queue_size)
    has_poses = poses_available()
    decode_slots = asyncio.Semaphore(MAX_CONCURRENT_DECODES)
    app = FastAPI(title="graspclip", version=__version__,
                  description="Task-oriented grasp prediction from an RGB image and an instruction.")
    app.state.pool = pool
    app.router.on_shutdown.append(pool.close)
    app.add_middleware(LastResort)

    def error(status: int, code: str, message: str, headers: dict | None = None):
        return JSONResponse(error_body(code, message), status_code=status, headers=headers)

    @app.exception_handler(ApiError)
    async def api_error(_request, exc: ApiError):
        headers = {UNAVAILABLE: {"Retry-After": str(RETRY_AFTER_S)}, REQUEST_TIMEOUT: CLOSE}.get(exc.status)
        return error(exc.status, exc.code, exc.message, headers)

    @app.exception_handler(ClientDisconnect)
    async def client_gone(request, _exc):  # not a server fault: one line, no traceback
        client = request.client
        log.info("client %s disconnected before sending its whole request", client.host if client else "?")
        return error(BAD_REQUEST, "client_disconnected", "the client went away mid-request")  # nobody reads it

    @app.exception_handler(StarletteHTTPException)
    async def http_error(_request, exc):
        return error(exc.status_code, STATUS_CODES.get(exc.status_code, "http_error"), str(exc.detail))

    @app.exception_handler(RequestValidationError)
    async def validation_error(_request, exc):
        return error(UNPROCESSABLE, "invalid_request", "; ".join(str(e.get("msg")) for e in exc.errors()))

    @app.post("/v1/grasps", response_model=GraspsResponse, response_model_exclude_none=True, responses=ERRORS,
              openapi_extra={"requestBody": REQUEST_BODY}, summary="Grasps for an image and an instruction")
    async def grasps(request: Request):
        start = time.monotonic()
        try:  # a body announced but never sent must not hold a connection open for ever
            raw = await asyncio.wait_for(parse_body(request, limits), limits.timeout_s)
        except (asyncio.TimeoutError, TimeoutError):
            raise ApiError(REQUEST_TIMEOUT, "body_timeout", f"the request body did not arrive within "
                                                           f"{limits.timeout_s:g} s (a Content-Length larger than "
                                                           "the body sent?)") from None
        try:
            async with decode_slots:
                req = await run_in_threadpool(build_request, raw, limits, build_calibration)
        except GraspclipError as exc:  # a library check the service's own did not anticipate
            raise ApiError(UNPROCESSABLE, "invalid_input", str(exc)) from None
        try:
            future = pool.submit(lambda model: inference.run(model, req, look))
        except PoolFull as exc:
            raise ApiError(UNAVAILABLE, "overloaded", f"{exc}; retry in a moment") from None
        remaining = max(0.0, limits.timeout_s - (time.monotonic() - start))
        try:
            return await asyncio.wait_for(asyncio.wrap_future(future), remaining)
        except (asyncio.TimeoutError, TimeoutError):
            raise ApiError(GATEWAY_TIMEOUT, "timeout", f"no answer within {limits.timeout_s:g} s; the server is "
                                                       "busy or the image is too large") from None
        except GraspclipError as exc:  # the model refused the input (e.g. an unsupported pixel format)
            raise ApiError(UNPROCESSABLE, "invalid_input", str(exc)) from None

    @app.get("/v1/health", response_model=HealthResponse, summary="Is a model loaded, and which")
    async def health():
        return HealthResponse(status="ok", model_loaded=True, encoder=config.encoder, preset=config.preset,
                              input_size=config.input_size, version=__version__, workers=pool.workers,
                              threads_per_worker=threads_per_worker, busy=pool.busy, waiting=pool.waiting,
                              queue_size=limits.queue_size, timeout_s=limits.timeout_s,
                              poses_available=has_poses, second_look=look is not None)

    @app.get("/v1/examples", response_model=list[Example], summary="The web page's example scenes")
    async def examples():
        return [Example(id=e["id"], name=e["name"], image_url=f"/examples/{e['file']}",
                        instructions=e["instructions"]) for e in manifest]

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    async def page():
        return HTMLResponse(files[PAGE], headers={"Cache-Control": "no-store"})

    @app.get("/static/{name}", include_in_schema=False)
    async def asset(name: str):
        if name not in ASSETS:
            raise ApiError(404, "not_found", "no such file")
        return Response(files[name], media_type=ASSETS[name], headers={"Cache-Control": "no-store"})

    @app.get("/examples/{name}", include_in_schema=False)
    async def example_image(name: str):
        if name not in example_images:
            raise ApiError(404, "not_found", "no such example")
        return Response(example_images[name], media_type="image/png")

    return app

"""The layers beneath the routes, made to answer in the service's one error shape.

Two places answer a request without the app's exception handlers:

* uvicorn's HTTP parser refuses malformed HTTP (a garbage request line, a non-numeric
  Content-Length) with a ``text/plain`` 400 before the app sees anything: :func:`http_protocol`
  is uvicorn's own protocol class with that answer in JSON (``invalid_http``);
* Starlette's outermost middleware answers an unhandled exception, then re-raises it, so uvicorn
  logs the traceback a second time: :class:`LastResort` answers it in JSON, logs it once and
  stops it there (the server lives on either way).
"""

from __future__ import annotations

import json
import logging

from .errors import INTERNAL, error_body

log = logging.getLogger("graspclip.serve")

JSON_HEADERS = [(b"content-type", b"application/json"), (b"connection", b"close")]


def _json(code: str, message: str) -> bytes:
    return json.dumps(error_body(code, message)).encode()


class _JsonBadRequest:
    """Mixin over a uvicorn HTTP protocol: its protocol-level 400 in the service's error shape."""

    def send_400_response(self, msg: str) -> None:
        body = _json("invalid_http", f"the request is not valid HTTP/1.1 ({msg.rstrip('.')}); nothing was read")
        head = [b"HTTP/1.1 400 Bad Request"]
        head += [name + b": " + value for name, value in self.server_state.default_headers]
        head += [name + b": " + value for name, value in JSON_HEADERS]
        head.append(b"content-length: " + str(len(body)).encode("ascii"))
        # Written raw and the connection closed, as uvicorn's own: the parser's state is past saving.
        self.transport.write(b"\r\n".join(head) + b"\r\n\r\n" + body)
        self.transport.close()


def http_protocol() -> type:
    """uvicorn's HTTP protocol class (what ``http="auto"`` picks: httptools if installed, else
    h11) answering malformed HTTP in JSON. Pass it as ``uvicorn.run(..., http=http_protocol())``."""
    from uvicorn.config import HTTP_PROTOCOLS
    from uvicorn.importer import import_from_string

    base = import_from_string(HTTP_PROTOCOLS["auto"])
    if not hasattr(base, "send_400_response"):  # another uvicorn: keep its own answer rather than break
        return base
    return type(f"Json{base.__name__}", (_JsonBadRequest, base), {})


class LastResort:
    """ASGI middleware: an exception no handler took becomes a JSON 500, logged once.

    It sits inside Starlette's ServerErrorMiddleware, which would answer too but then re-raise
    the exception for the server to log again (a second full traceback per failed request).
    """

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message):
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception as exc:  # noqa: BLE001 - the point of this layer: no request stops the server
            log.exception("unexpected error while serving %s %s", scope.get("method"), scope.get("path"))
            if started:  # half a response went out: nothing valid can follow it
                return
            body = _json("internal_error", f"{type(exc).__name__}: the server failed on this request; the "
                                           "details are in its log")
            await send({"type": "http.response.start", "status": INTERNAL,
                        "headers": JSON_HEADERS + [(b"content-length", str(len(body)).encode("ascii"))]})
            await send({"type": "http.response.body", "body": body})


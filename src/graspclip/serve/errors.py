"""The service's one error shape: HTTP status + ``{"error": {"code", "message"}}``.

``code`` is a stable machine-readable name (clients branch on it); ``message`` says what was
wrong and how to fix it, for a person reading a log.
"""

from __future__ import annotations

# (status, code) pairs used by the service; docs/serving.md lists them with their causes.
BAD_REQUEST = 400
NOT_FOUND = 404
METHOD_NOT_ALLOWED = 405
REQUEST_TIMEOUT = 408
PAYLOAD_TOO_LARGE = 413
UNSUPPORTED_MEDIA_TYPE = 415
UNPROCESSABLE = 422
INTERNAL = 500
NOT_IMPLEMENTED = 501
UNAVAILABLE = 503
GATEWAY_TIMEOUT = 504


class ApiError(Exception):
    """A request the service refuses, with the status and code it answers."""

    def __init__(self, status: int, code: str, message: str):
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message

    def body(self) -> dict:
        return error_body(self.code, self.message)


def error_body(code: str, message: str) -> dict:
    return {"error": {"code": code, "message": message}}

"""A route that raises, added to a real app, to see what a server error shows the client."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.testclient import TestClient
from httpx import Response


def crash_reply(app: FastAPI, secret: str) -> Response:
    """The reply to a request whose route raises ``RuntimeError(secret)``: a bare 500 that
    shows neither the message nor a traceback."""
    @app.get("/crash-for-test")
    def crash() -> None:
        raise RuntimeError(secret)

    with TestClient(app, raise_server_exceptions=False) as client:
        reply = client.get("/crash-for-test")
    assert reply.status_code == 500
    assert secret not in reply.text and "Traceback" not in reply.text
    return reply

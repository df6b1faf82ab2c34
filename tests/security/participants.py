"""Helpers that bring a participant to a given point of the demo study over the API."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.api.walker import answer_page


def enter(client: TestClient, slug: str = "demo") -> tuple[str, dict[str, str]]:
    reply = client.post(f"/api/v1/studies/{slug}/participants", json={"recruitment": {}})
    assert reply.status_code == 201, reply.text
    token = reply.json()["token"]
    return token, {"Authorization": f"Bearer {token}"}


def to_first_round(client: TestClient, headers: dict[str, str]) -> dict[str, Any]:
    """Consent, answer and continue until the first round; returns its page."""
    page: dict[str, Any] = client.get("/api/v1/me", headers=headers).json()
    for _ in range(50):
        if page["kind"] == "round":
            return page
        page = answer_page(client, page, headers)
    raise AssertionError("no round reached")

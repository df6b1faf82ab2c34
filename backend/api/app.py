"""The FastAPI application factory."""

from __future__ import annotations

from fastapi import FastAPI

from backend.map_library import load_maps


def create_app() -> FastAPI:
    app = FastAPI(title="Mixed-initiative teaming study server")
    maps = load_maps()  # fail at start-up, not mid-study, if a shipped map is broken

    @app.get("/health")
    def health() -> dict[str, object]:
        return {"status": "ok", "maps": sorted(maps)}

    return app

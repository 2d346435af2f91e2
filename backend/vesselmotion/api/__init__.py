"""FastAPI app factory, routers per resource, dependencies and error handling."""

from .app import create_app

__all__ = ["create_app"]

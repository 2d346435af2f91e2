"""Storage: SQLAlchemy 2 models, sessions and repositories (every query lives in
``db.repositories``). Helpers flush; the caller commits at its request or task boundary.
"""

from .session import engine_from_settings, make_engine, session_factory, session_scope

__all__ = ["engine_from_settings", "make_engine", "session_factory", "session_scope"]

"""The Celery application, configured from Settings only.

One code path serves both set-ups: the embedded one (kombu's ``filesystem://`` broker and
``file://`` results under ``VM_DATA_DIR``) and production (Redis); only the URLs differ.
Long tasks are acknowledged late and rejected when their worker process dies, and each
worker process takes one task at a time.

``celery -A vesselmotion.workers.celery_app worker`` finds ``app`` here; it is built on
first access, so importing this module reads no settings.
"""

from __future__ import annotations

import sys
from datetime import timedelta
from pathlib import Path
from typing import Any

from celery import Celery

from ..settings import Settings, SettingsError, load_settings

__all__ = ["create_celery", "celery_config", "TASK_MODULES"]

TASK_MODULES = ["vesselmotion.workers.tasks", "vesselmotion.workers.jobs",
                "vesselmotion.workers.webhooks"]


def _transport_options(settings: Settings) -> dict[str, Any]:
    assert settings.broker_url is not None
    if settings.broker_url.startswith("filesystem://"):
        queue = settings.celery_dir / "queue"
        return {"data_folder_in": str(queue), "data_folder_out": str(queue),
                "control_folder": str(settings.celery_dir / "control"),
                "store_processed": False,
                # The folder is polled; 0.2 s keeps a ping round trip short and costs little.
                "polling_interval": 0.2}
    if settings.broker_url.startswith(("redis://", "rediss://")):
        # A task not acknowledged within this time is delivered again (acks_late):
        # longer than any single task may run.
        return {"visibility_timeout": 6 * 3600, "socket_connect_timeout": 5}
    return {}


def celery_config(settings: Settings) -> dict[str, Any]:
    """Celery settings derived from ``settings``."""
    return {
        "broker_url": settings.broker_url,
        "result_backend": settings.result_backend,
        "broker_transport_options": _transport_options(settings),
        "broker_connection_retry_on_startup": True,
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "worker_prefetch_multiplier": 1,
        "task_serializer": "json",
        "result_serializer": "json",
        "accept_content": ["json"],
        "timezone": "UTC",
        "enable_utc": True,
        "result_expires": timedelta(days=1),
        "task_track_started": True,
        "include": TASK_MODULES,
    }


def _make_folders(settings: Settings) -> None:
    if settings.broker_url and settings.broker_url.startswith("filesystem://"):
        for name in ("queue", "control"):
            (settings.celery_dir / name).mkdir(parents=True, exist_ok=True)
    if settings.result_backend and settings.result_backend.startswith("file://"):
        Path(settings.result_backend.removeprefix("file://")).mkdir(parents=True, exist_ok=True)


def create_celery(settings: Settings) -> Celery:
    """A Celery app for ``settings`` (the embedded folders are created when missing)."""
    _make_folders(settings)
    app = Celery("vesselmotion", set_as_current=False)
    app.conf.update(celery_config(settings))
    return app


_app: Celery | None = None


def __getattr__(name: str) -> Celery:
    """``app`` (and ``celery``): the worker's app, from the environment's settings."""
    global _app
    if name not in ("app", "celery"):
        raise AttributeError(name)
    if _app is None:
        try:
            _app = create_celery(load_settings())
        except SettingsError as err:
            print(f"error: {err}", file=sys.stderr)
            raise SystemExit(2) from None
        _app.set_current()
    return _app

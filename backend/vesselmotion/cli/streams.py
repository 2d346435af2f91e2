"""``vesselmotion streams``: run the live-stream consumers, list the streams."""

from __future__ import annotations

import signal
import threading

import click

from ..errors import VesselMotionError
from . import main

__all__ = ["streams"]


class StreamsConfigError(VesselMotionError):
    """The set-up does not allow running the streams in a process of their own."""


@main.group()
def streams() -> None:
    """Live camera streams (start and stop them through the API)."""


@streams.command("run")
@click.option("--max-streams", default=16, show_default=True, type=click.IntRange(1),
              help="Most streams this process takes on (others go to other processes).")
@click.option("--poll", "poll_s", default=1.0, show_default=True, type=click.FloatRange(0.1, 60),
              help="Seconds between two looks at the database.")
def run(max_streams: int, poll_s: float) -> None:
    """Measure every live stream source until SIGTERM or Ctrl-C (needs VM_REDIS_URL).

    Streams resume where they were after a restart. Several of these processes share the
    streams through leases in Redis; one that dies has its streams taken over.
    """
    from ..db.session import engine_from_settings, session_factory
    from ..live.channel import channel_from_settings
    from ..settings import load_settings, redact_url
    from ..workers.alarms import live_alarms
    from ..workers.celery_app import create_celery
    from ..workers.streams import ManagerConfig, StreamManager

    settings = load_settings()
    if not settings.redis_url:
        raise StreamsConfigError(
            "VM_REDIS_URL is not set: without Redis the live channel is in-process, so the "
            "streams run inside `vesselmotion serve`; set VM_REDIS_URL to run them apart")
    engine = engine_from_settings(settings)
    channel = channel_from_settings(settings)
    sessions = session_factory(engine)
    manager = StreamManager(sessions, channel,
                            ManagerConfig(poll_s=poll_s, max_streams=max_streams),
                            alarms=live_alarms(sessions, channel, settings,
                                               create_celery(settings)))
    done = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: done.set())
    manager.start()
    click.echo(f"streams: running as {manager.owner} (channel {redact_url(settings.redis_url)})",
               err=True)
    try:
        done.wait()
    finally:
        click.echo("streams: stopping...", err=True)
        manager.stop()
        channel.close()
        engine.dispose()


@streams.command("list")
def list_streams() -> None:
    """The stream sources with their status and, when running, their figures."""
    from ..db.repositories import sources
    from ..db.session import engine_from_settings, session_factory, session_scope
    from ..live.channel import channel_from_settings
    from ..settings import load_settings
    from ..workers.streams import health_key

    settings = load_settings()
    engine = engine_from_settings(settings)
    channel = channel_from_settings(settings)
    try:
        with session_scope(session_factory(engine)) as session:
            rows = [s for s in sources.list_sources(session) if s.kind == "stream"]
        for source in rows:
            health = channel.get_state(health_key(source.id)) or {}
            figures = (f"  {health.get('fps_measured', 0):.1f} fps, dropped "
                       f"{health.get('frames_dropped', 0)}, reconnects {health.get('reconnects', 0)}"
                       if health.get("state") == "streaming" else "")
            click.echo(f"{source.id}\tberth {source.berth_id}\t{source.status}\t{source.uri}{figures}")
    finally:
        channel.close()
        engine.dispose()

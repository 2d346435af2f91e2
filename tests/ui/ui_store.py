"""Stored recordings of known motions for the browser tests, written straight into the
running UI server's database (conftest.py's ``ui_server``; embedded SQLite in WAL mode, so
the server reads them at once).

There is no API that stores measured samples without measuring a video, and the analysis
pages read stored sources: these helpers put a source, its berth, camera and vessel and
its samples in place, as the measuring worker would, with status "ready".
"""

from __future__ import annotations

import itertools
import uuid
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from sqlalchemy.orm import Session

from conftest import UiServer

from vesselmotion.db.repositories import berths, cameras, sources, vessels
from vesselmotion.db.repositories.samples import insert_samples
from vesselmotion.db.session import engine_from_settings, session_factory, session_scope
from vesselmotion.settings import load_settings

__all__ = ["store_recording", "new_berth"]

_count = itertools.count(1)


@contextmanager
def _session(server: UiServer) -> Iterator[Session]:
    """A unit of work on the server's database (committed at the end)."""
    # As the server was started (conftest._env): embedded, its database in the data dir,
    # whatever VM_* variables this test process has.
    settings = load_settings(env_file=None, environment="embedded", data_dir=server.data_dir, database_url=None)
    engine = engine_from_settings(settings)
    try:
        with session_scope(session_factory(engine)) as session:
            yield session
    finally:
        engine.dispose()


def new_berth(server: UiServer, label: str) -> int:
    """A new berth (unique name from ``label``); its id."""
    with _session(server) as session:
        return berths.create_berth(session, f"{label} {uuid.uuid4().hex[:6]}").id


def store_recording(server: UiServer, t_s: np.ndarray, motions: np.ndarray, name: str,
                    berth_id: int | None = None, fps: float = 25.0) -> int:
    """A recording source holding ``motions`` (n, 6: surge, sway, heave [m], roll, pitch,
    yaw [deg]) at ``t_s`` (s), every frame measured; its id. A new berth unless given."""
    t = np.asarray(t_s, dtype=float)
    m = np.asarray(motions, dtype=float)
    if m.shape != (t.size, 6):
        raise ValueError(f"motions must have shape ({t.size}, 6), got {m.shape}")
    k = next(_count)
    tag = uuid.uuid4().hex[:6]
    with _session(server) as session:
        if berth_id is None:
            berth_id = berths.create_berth(session, f"Test basin {tag}").id
        camera = cameras.create_camera(session, berth_id, f"cam {tag}")
        vessel = vessels.create_vessel(session, f"model {tag}", {"name": f"model {tag}"}, scale=1.0)
        spec = sources.SourceSpec(kind="recording", berth_id=berth_id, camera_id=camera.id, vessel_id=vessel.id,
                                  uri=f"/videos/ui-test-{tag}-{k}.mp4", fps=fps, name=name)
        source_id = sources.create_source(session, spec).id
        rows = [(i, float(ti), *map(float, mi), 0.1, 12, "ok") for i, (ti, mi) in enumerate(zip(t, m))]
        insert_samples(session, source_id, rows)
        sources.set_source_status(session, source_id, "ready")
    return source_id

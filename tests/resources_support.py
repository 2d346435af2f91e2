"""Shared pieces of the resource and motion tests: synthetic sample rows, a source, and
an app with API keys for each role (fixture ``resource_api``).

``sample_rows`` makes rows ``(frame, t_s, surge..yaw, rms_px, n_points, status)`` of a
known record: each motion a sine of its own amplitude and period (so expected values are
hand-computable), with chosen frames ``lost``, an optional ``no_signal`` outage and an
optional hole without rows.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import pytest
from auth_support import ROLES, api_key_headers
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from vesselmotion.api.app import create_app
from vesselmotion.db.repositories import berths, cameras, sources, vessels
from vesselmotion.db.repositories.samples import insert_samples
from vesselmotion.db.session import session_scope
from vesselmotion.settings import load_settings

__all__ = ["AMPLITUDES", "PERIODS_S", "sample_rows", "add_source", "motion_values", "Api",
           "resource_api"]

#: Per dof (surge, sway, heave, roll, pitch, yaw): amplitude (m or deg) and period (s).
AMPLITUDES = (0.3, 0.2, 0.1, 2.0, 0.5, 1.0)
PERIODS_S = (60.0, 45.0, 9.0, 11.0, 13.0, 120.0)
_names = itertools.count(1)


def motion_values(t_s: np.ndarray) -> np.ndarray:
    """The six motions (n, 6) of the synthetic record at ``t_s``."""
    t = np.asarray(t_s, dtype=float)[:, None]
    return np.asarray(AMPLITUDES) * np.sin(2 * np.pi * t / np.asarray(PERIODS_S))


def sample_rows(n: int, fps: float = 25.0, lost: Iterable[int] = (),
                outage: tuple[int, int] | None = None, hole: tuple[int, int] | None = None,
                t0_s: float = 0.0) -> list[tuple]:
    """``n`` frames at ``fps`` from ``t0_s``; ``lost`` frames, ``outage`` = [first, end)
    frames ``no_signal``, ``hole`` = [first, end) frames not stored at all."""
    frame = np.arange(n)
    t = t0_s + frame / fps
    motions = motion_values(t)
    bad = np.zeros(n, dtype=bool)
    bad[list(lost)] = True
    status = np.where(bad, "lost", "ok").astype(object)
    if outage is not None:
        status[outage[0]:outage[1]] = "no_signal"
        bad[outage[0]:outage[1]] = True
    motions[bad] = np.nan
    keep = np.ones(n, dtype=bool)
    if hole is not None:
        keep[hole[0]:hole[1]] = False
    rows = zip(frame.tolist(), t.tolist(), *motions.T.tolist(),
               np.where(bad, np.nan, 0.1).tolist(), np.where(bad, 0, 12).tolist(),
               status.tolist())
    return [row for row, k in zip(rows, keep.tolist()) if k]


def add_source(session: Session, rows: list[tuple] | None = None, fps: float | None = 25.0,
               scale: float = 1.0, kind: str = "recording", berth_id: int | None = None) -> int:
    """A source (with a new berth, camera and vessel unless ``berth_id`` is given) holding
    ``rows``; its id. The caller commits."""
    k = next(_names)
    if berth_id is None:
        berth_id = berths.create_berth(session, f"Quay {k}").id
    camera = cameras.create_camera(session, berth_id, f"cam {k}")
    vessel = vessels.create_vessel(session, f"vessel {k}", {"name": f"vessel {k}"}, scale=scale)
    uri = f"/videos/run{k}.mp4" if kind == "recording" else f"rtsp://192.0.2.1/s{k}"
    spec = sources.SourceSpec(kind=kind, berth_id=berth_id, camera_id=camera.id,
                              vessel_id=vessel.id, uri=uri, fps=fps, name=f"run {k}")
    source_id = sources.create_source(session, spec).id
    if rows:
        insert_samples(session, source_id, rows)
    return source_id


@dataclass(frozen=True)
class Api:
    """An app refusing anonymous requests, its client and API-key headers per role."""

    app: FastAPI
    client: TestClient
    headers: dict[str, dict[str, str]]

    @property
    def admin(self) -> dict[str, str]:
        return self.headers["admin"]

    @property
    def viewer(self) -> dict[str, str]:
        return self.headers["viewer"]

    def session(self):  # noqa: ANN201 - a context manager
        """A unit of work on the app's database."""
        return session_scope(self.app.state.sessions)


@pytest.fixture
def resource_api(clean_env, migrated_url) -> Iterator[Api]:  # noqa: ANN001
    """:class:`Api` on the migrated database; anonymous requests are refused."""
    settings = load_settings(env_file=None, data_dir=clean_env / "data",
                             database_url=migrated_url, anonymous_role="none")
    app = create_app(settings)
    with TestClient(app) as client:
        yield Api(app, client, {role: api_key_headers(app, role) for role in ROLES})

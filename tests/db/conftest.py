"""Fixtures of the database tests: a source with its berth, camera and vessel."""

from __future__ import annotations

import pytest

from vesselmotion.db.repositories import berths, cameras, sources, vessels


@pytest.fixture
def source_id(session) -> int:  # noqa: ANN001
    """A recording source (with berth, camera and vessel) in the test database."""
    berth = berths.create_berth(session, "Quay 1")
    camera = cameras.create_camera(session, berth.id, "cam A")
    vessel = vessels.create_vessel(session, "model", {"name": "model"}, scale=100)
    spec = sources.SourceSpec(kind="recording", berth_id=berth.id, camera_id=camera.id,
                              vessel_id=vessel.id, uri="/videos/run1.mp4")
    return sources.create_source(session, spec).id

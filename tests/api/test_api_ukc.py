"""``/api/v1/berths/{id}/ukc``: stored inputs (operator writes, viewer reads) and the UKC of the latest motions."""

from __future__ import annotations

import numpy as np
import pytest
from analysis_support import motions_of
from auth_support import api_key_headers, fast_argon2, make_auth_app  # noqa: F401

from vesselmotion.db.repositories import berths, cameras, sources, vessels
from vesselmotion.db.repositories.samples import insert_samples, rows_from_series
from vesselmotion.db.session import session_scope

SETTINGS = {"depth_to_chart_datum_m": 15.0, "static_draft_m": 12.0, "length_m": 250.0, "beam_m": 40.0,
            "kg_m": 10.0, "tide_levels": {"t": [0.0, 100.0], "level": [1.0, 2.0]}, "threshold_m": 3.5}


def _berth_with_source(app, series) -> tuple[int, int]:  # noqa: ANN001
    with session_scope(app.state.sessions) as session:
        berth = berths.create_berth(session, "Quay UKC")
        camera = cameras.create_camera(session, berth.id, "cam")
        vessel = vessels.create_vessel(session, "ship", {"name": "ship"})
        source = sources.create_source(session, sources.SourceSpec("recording", berth.id, camera.id, vessel.id, "/v.mp4"))
        insert_samples(session, source.id, rows_from_series(series))
        return berth.id, source.id


def test_settings_and_latest_ukc(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer, operator = api_key_headers(app, "viewer"), api_key_headers(app, "operator")
    # Heave down 0.2 m, then rolled 3 deg at the end (t = 50 s).
    t = np.arange(0, 51, 1.0)
    roll = np.where(t == 50, 3.0, 0.0)
    berth_id, source_id = _berth_with_source(app, motions_of(t, {"heave": np.full(t.size, -0.2), "roll": roll}))
    url = f"/api/v1/berths/{berth_id}/ukc"
    assert client.get(url + "/settings", headers=viewer).status_code == 404
    # Not configured is a state of the live value, not a missing resource.
    unconfigured = client.get(url, headers=viewer)
    assert unconfigured.status_code == 200 and unconfigured.json()["configured"] is False
    assert client.get("/api/v1/berths/9999/ukc", headers=viewer).status_code == 404
    assert client.put(url + "/settings", headers=viewer, json=SETTINGS).status_code == 403
    stored = client.put(url + "/settings", headers=operator, json=SETTINGS)
    assert stored.status_code == 200, stored.text
    assert client.get(url + "/settings", headers=viewer).json()["tide_levels"] == SETTINGS["tide_levels"]
    answer = client.get(url, headers=viewer, params={"window_s": 30})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["configured"] is True
    assert body["source_id"] == source_id and body["t0_s"] == 20.0 and body["t1_s"] == 50.0
    # At t = 50 s: tide 1.5 m; sinkage = 0.2 + (B/2) sin 3 - KG (1 - cos 3).
    sinkage = 0.2 + 20 * np.sin(np.radians(3)) - 10 * (1 - np.cos(np.radians(3)))
    latest = body["latest"]
    assert latest["ukc_m"] == pytest.approx(15 + 1.5 - 12 - sinkage)
    assert latest["corner"].endswith("starboard") and latest["below_threshold"] is True
    assert body["min_ukc_m"] == pytest.approx(latest["ukc_m"])


def test_bad_settings_are_refused(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    operator = api_key_headers(app, "operator")
    berth_id, _ = _berth_with_source(app, motions_of(np.arange(3.0), {}))
    url = f"/api/v1/berths/{berth_id}/ukc/settings"
    both = client.put(url, headers=operator, json={**SETTINGS, "tide_m": 1.0})
    assert both.status_code == 422 and "one of them" in both.json()["detail"]
    wide = client.put(url, headers=operator, json={**SETTINGS, "bilge_radius_m": 30.0})
    assert wide.status_code == 422 and "exceeds half the beam" in wide.json()["detail"]
    assert client.put("/api/v1/berths/9999/ukc/settings", headers=operator, json=SETTINGS).status_code == 404
    # Levels that do not cover the samples: the reason, not a number.
    client.put(url, headers=operator, json={**SETTINGS, "tide_levels": {"t": [100.0, 200.0], "level": [1.0, 1.0]}})
    late = client.get(f"/api/v1/berths/{berth_id}/ukc", headers=api_key_headers(app, "viewer"))
    assert late.status_code == 422 and "tide levels only from" in late.json()["detail"]

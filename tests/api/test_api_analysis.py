"""``/api/v1/analysis/*``: compare, repeatability and verification over uploads and stored sources."""

from __future__ import annotations

import io

import numpy as np
import pytest
from analysis_support import broadband, motions_of
from auth_support import api_key_headers, fast_argon2, make_auth_app  # noqa: F401

from vesselmotion.db.repositories import berths, cameras, sources, vessels
from vesselmotion.db.repositories.samples import insert_samples, rows_from_series
from vesselmotion.db.session import session_scope
from vesselmotion.formats.motions import motions_to_csv_lines

BASE = "/api/v1/analysis"
T = np.arange(0, 90, 0.04)


def _csv(series) -> bytes:  # noqa: ANN001
    return "".join(motions_to_csv_lines(series)).encode()


def _measured():
    return motions_of(T, {"heave": 0.01 * broadband(T), "pitch": 0.8 * broadband(T, 3)})


def _reference(lag_s: float = 0.25, gain: float = 1.0) -> bytes:
    tau = np.arange(1.0, 85.0, 0.02)
    x = tau + lag_s
    lines = ["# length_unit: mm", "t,heave,pitch"]
    lines += [f"{t:.3f},{1000 * 0.01 * h / gain:.6f},{0.8 * p / gain:.7f}"
              for t, h, p in zip(tau, broadband(x), broadband(x, 3))]
    return ("\n".join(lines) + "\n").encode()


def _stored_source(app, series) -> int:  # noqa: ANN001
    with session_scope(app.state.sessions) as session:
        berth = berths.create_berth(session, "Quay 9")
        camera = cameras.create_camera(session, berth.id, "cam")
        vessel = vessels.create_vessel(session, "model", {"name": "model"}, scale=100)
        source = sources.create_source(session, sources.SourceSpec("recording", berth.id, camera.id, vessel.id,
                                                                   "/videos/x.mp4"))
        insert_samples(session, source.id, rows_from_series(series))
        return source.id


def test_compare_upload_and_stored_source(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer = api_key_headers(app, "viewer")
    files = {"motions": ("run.csv", _csv(_measured()), "text/csv"), "reference": ("ref.csv", _reference(), "text/csv")}
    answer = client.post(f"{BASE}/compare", headers=viewer, files=files,
                         data={"estimate_drift": "false", "figures": "true"})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["clock"]["lag_s"] == pytest.approx(0.25, abs=0.002)
    assert body["dofs"]["heave"]["gain"] == pytest.approx(1.0, rel=0.01)
    assert set(body["dofs"]) == {"heave", "pitch"}
    assert len(body["figures"]) == 2 and body["figures"][0]["data"][0]["type"] == "scatter"
    # The same through a stored source; a gain declared in the reference shows up.
    source_id = _stored_source(app, _measured())
    answer = client.post(f"{BASE}/compare", headers=viewer, data={"source_id": str(source_id), "dofs": "pitch"},
                         files={"reference": ("ref.csv", _reference(0.1, gain=0.95), "text/csv")})
    assert answer.status_code == 200, answer.text
    assert answer.json()["dofs"]["pitch"]["gain"] == pytest.approx(0.95, rel=0.01)
    assert list(answer.json()["dofs"]) == ["pitch"]


def test_compare_refusals(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    ref = {"reference": ("ref.csv", _reference(), "text/csv")}
    assert client.post(f"{BASE}/compare", files=ref, data={"source_id": "1"}).status_code == 401
    viewer = api_key_headers(app, "viewer")
    bad = client.post(f"{BASE}/compare", headers=viewer, data={"source_id": "9999"}, files=ref)
    assert bad.status_code == 404
    both = client.post(f"{BASE}/compare", headers=viewer, files={**ref, "motions": ("m.csv", b"x", "text/csv")},
                       data={"source_id": "1"})
    assert both.status_code == 422 and "either" in both.json()["detail"]
    broken = client.post(f"{BASE}/compare", headers=viewer, files={
        "motions": ("run.csv", _csv(_measured()), "text/csv"),
        "reference": ("ref.csv", b"t,heave\n0,1\n0.1,oops\n", "text/csv")})
    assert broken.status_code == 422
    assert broken.json()["detail"] == "ref.csv: line 3 column heave: a number or empty, got 'oops'"
    apart = client.post(f"{BASE}/compare", headers=viewer, data={"max_lag_s": "1"}, files={
        "motions": ("run.csv", _csv(_measured()), "text/csv"),
        "reference": ("ref.csv", b"t,heave\n1000,1\n1000.1,2\n1000.2,1.5\n1000.3,1\n1000.4,3\n", "text/csv")})
    assert apart.status_code == 422 and "overlap" in apart.json()["detail"]


def test_repeatability_of_uploads_and_sources(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer = api_key_headers(app, "viewer")
    rng = np.random.default_rng(2)
    noisy = motions_of(T, {"heave": 0.01 * broadband(T) + 5e-4 * rng.standard_normal(T.size),
                           "pitch": 0.8 * broadband(T, 3)})
    source_id = _stored_source(app, noisy)
    answer = client.post(f"{BASE}/repeatability", headers=viewer,
                         files=[("runs", ("a.csv", _csv(_measured()), "text/csv")),
                                ("runs", ("b.csv", _csv(_measured()), "text/csv"))],
                         data={"source_ids": str(source_id), "dofs": "heave", "figures": "true"})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["runs"] == ["a.csv", "b.csv", f"source {source_id}"]
    rmse = {(p["i"], p["j"]): p["rmse"]["heave"] for p in body["pairs"]}
    assert rmse[(0, 1)] < 1e-9                                  # identical runs
    assert rmse[(0, 2)] == pytest.approx(5e-4, rel=0.06)         # one noisy run: RMSE = sigma
    assert body["figures"][0]["layout"]["grid"]["rows"] == 1
    one = client.post(f"{BASE}/repeatability", headers=viewer, files=[("runs", ("a.csv", _csv(_measured()), "text/csv"))])
    assert one.status_code == 422 and "at least 2 runs" in one.json()["detail"]


def test_verification_from_pairs_and_files(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer = api_key_headers(app, "viewer")
    t = np.arange(0, 10, 0.1)
    still = motions_of(t, {"sway": np.full(t.size, 0.0495)})
    source_id = _stored_source(app, motions_of(t, {"roll": np.full(t.size, 30.3)}))
    # Sway 50 mm measured 49.5 mm (1 %, -0.025 m at 1:50); roll 30 deg measured 30.3 deg (1 %).
    pairs = f"# length_unit: mm\n# scale: 50\nmotions,sway,roll\nsway50.csv,50,\nsource:{source_id},,30\n"
    answer = client.post(f"{BASE}/verification", headers=viewer, data={"figures": "true"},
                         files=[("pairs", ("pairs.csv", pairs.encode(), "text/csv")),
                                ("motions", ("sway50.csv", _csv(still), "text/csv"))])
    assert answer.status_code == 200, answer.text
    body = answer.json()
    sway, roll = body["rows"]
    assert sway["error_percent"] == pytest.approx(1.0) and sway["error_prototype"] == pytest.approx(-0.025)
    assert sway["meets_criterion"] is True and body["scale"] == 50
    assert roll["error_percent"] == pytest.approx(1.0) and roll["meets_criterion"] is None
    assert len(body["figures"]) == 4
    missing = client.post(f"{BASE}/verification", headers=viewer,
                          files=[("pairs", ("pairs.csv", pairs.encode(), "text/csv"))])
    assert missing.status_code == 422 and "'sway50.csv', which was not uploaded" in missing.json()["detail"]


def test_ukc_of_an_upload(make_auth_app) -> None:  # noqa: ANN001, F811
    app, client, _ = make_auth_app()
    viewer = api_key_headers(app, "viewer")
    # A 5 deg roll of a 40 m beam barge, KG 8 m: the low bilge sinks (B/2) sin 5 - KG (1 - cos 5).
    t = np.arange(0, 10, 0.5)
    rolled = motions_of(t, {"roll": np.full(t.size, 5.0)})
    sinkage = 20 * np.sin(np.radians(5)) - 8 * (1 - np.cos(np.radians(5)))
    form = {"depth_m": "16", "draft_m": "12", "length_m": "250", "beam_m": "40", "kg_m": "8", "threshold_m": "5"}
    answer = client.post(f"{BASE}/ukc", headers=viewer, data=form,
                         files={"motions": ("m.csv", _csv(rolled), "text/csv"),
                                "tide": ("tide.csv", b"t,level\n0,1.0\n20,2.0\n", "text/csv")})
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["min_ukc_m"] == pytest.approx(16 + 1.0 - 12 - sinkage)
    assert body["min_at_t_s"] == 0.0 and body["min_corner"] == "aft starboard"
    assert body["fraction_below_threshold"] == 1.0
    neither = client.post(f"{BASE}/ukc", headers=viewer, data=form, files={"motions": ("m.csv", _csv(rolled), "text/csv")})
    assert neither.status_code == 422 and "tide" in neither.json()["detail"]
    short = client.post(f"{BASE}/ukc", headers=viewer, data=form,
                        files={"motions": ("m.csv", _csv(rolled), "text/csv"),
                               "tide": ("tide.csv", b"t,level\n0,1.0\n5,2.0\n", "text/csv")})
    assert short.status_code == 422 and "tide levels only from" in short.json()["detail"]

"""Round trips through every repository, on SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone

import pytest
from sqlalchemy.exc import IntegrityError

from vesselmotion.db.repositories import (alarms, berths, cameras, jobs, sources, users,
                                          vessels, webhooks)

T0 = datetime(2024, 5, 1, 12, 0, tzinfo=timezone.utc)
CAMERA_JSON = {"image_size": [1920, 1080], "camera_matrix": [[1500, 0, 960], [0, 1500, 540],
                                                              [0, 0, 1]],
               "dist_coeffs": [-0.1, 0.05, 0, 0, 0], "rms_px": 0.21}


def _fresh(session, obj):  # noqa: ANN001, ANN202
    """Read ``obj`` back from the database, not from the identity map."""
    session.flush()
    session.expire_all()
    return session.get(type(obj), obj.id if hasattr(obj, "id") else obj.camera_id)


def test_berth_round_trip_and_update(session) -> None:
    berth = berths.create_berth(session, "Quay 7", description="ro-ro berth",
                                criteria_preset="pianc-roro",
                                criteria_overrides={"surge": {"max": 0.8}}, water_depth_m=12.5)
    back = _fresh(session, berth)
    assert (back.name, back.description, back.criteria_preset) == (
        "Quay 7", "ro-ro berth", "pianc-roro")
    assert back.criteria_overrides == {"surge": {"max": 0.8}}
    assert back.water_depth_m == 12.5 and back.quay_heading_deg is None
    berths.update_berth(session, berth.id, water_depth_m=13.0)
    assert _fresh(session, berth).water_depth_m == 13.0
    assert berths.get_berth_by_name(session, "Quay 7").id == berth.id
    assert berths.get_berth_by_name(session, "nowhere") is None
    assert [b.name for b in berths.list_berths(session)] == ["Quay 7"]
    assert berths.update_berth(session, 999, name="x") is None


def test_berth_refuses_unknown_fields(session) -> None:
    with pytest.raises(ValueError, match="unknown berth field"):
        berths.create_berth(session, "Q", depth=3)


def test_empty_listings(session) -> None:
    assert berths.list_berths(session) == []
    assert vessels.list_vessels(session) == []
    assert sources.list_sources(session) == []
    assert users.list_users(session) == []


def test_timestamps_come_back_timezone_aware_utc(session) -> None:
    berth = berths.create_berth(session, "Q")
    created = _fresh(session, berth).created_at
    assert created.tzinfo is not None and created.utcoffset() == timedelta(0)
    assert abs(datetime.now(timezone.utc) - created) < timedelta(minutes=5)


def test_naive_datetimes_are_refused(session) -> None:
    from sqlalchemy.exc import StatementError

    berth = berths.create_berth(session, "Q")
    berth.created_at = datetime(2024, 1, 1)
    with pytest.raises(StatementError, match="naive datetime"):
        session.flush()


def test_offset_datetimes_are_stored_as_the_same_instant(session, source_id: int) -> None:
    at = datetime(2024, 5, 1, 14, 0, tzinfo=timezone(timedelta(hours=2)))  # = 12:00 UTC
    source = sources.get_source(session, source_id)
    event = alarms.record_event(session, alarms.EventSpec(
        berth_id=source.berth_id, dof="roll", from_state="normal", to_state="warning",
        statistic="peak_to_peak", value=2.1, threshold=2.0, criterion=2.5, window_s=600,
        t_s=at.timestamp(), at=at))
    assert _fresh(session, event).at == T0


def test_camera_calibrations_keep_one_active(session) -> None:
    berth = berths.create_berth(session, "Q")
    camera = cameras.create_camera(session, berth.id, "cam", stream_url="rtsp://10.0.0.5/s1")
    first = cameras.add_calibration(session, camera.id, CAMERA_JSON)
    second = cameras.add_calibration(session, camera.id, {**CAMERA_JSON, "rms_px": 0.18})
    assert cameras.active_calibration(session, camera.id).id == second.id
    assert second.rms_px == 0.18 and first.rms_px == 0.21
    cameras.activate_calibration(session, first.id)
    session.expire_all()
    assert cameras.active_calibration(session, camera.id).id == first.id
    assert [c.active for c in cameras.list_calibrations(session, camera.id)] == [True, False]
    assert cameras.list_calibrations(session, camera.id)[0].camera_json == CAMERA_JSON


def test_database_refuses_two_active_calibrations(session) -> None:
    from vesselmotion.db.models import CameraCalibration

    berth = berths.create_berth(session, "Q")
    camera = cameras.create_camera(session, berth.id, "cam")
    cameras.add_calibration(session, camera.id, CAMERA_JSON)
    session.add(CameraCalibration(camera_id=camera.id, camera_json=CAMERA_JSON, active=True))
    with pytest.raises(IntegrityError):
        session.flush()


def test_camera_credentials_are_kept_apart_and_hidden(session) -> None:
    berth = berths.create_berth(session, "Q")
    camera = cameras.create_camera(session, berth.id, "cam", stream_url="rtsp://10.0.0.5/s1")
    cameras.set_credentials(session, camera.id, "operator", "s3cr3t-pw")
    cameras.set_credentials(session, camera.id, "operator", "n3w-pw")
    credential = cameras.get_credentials(session, camera.id)
    assert (credential.username, credential.password) == ("operator", "n3w-pw")
    assert "n3w-pw" not in repr(credential) and "operator" not in repr(credential)
    assert cameras.get_camera(session, camera.id).stream_url == "rtsp://10.0.0.5/s1"
    assert [c.name for c in cameras.list_cameras(session, berth.id)] == ["cam"]


def test_vessel_with_targets_round_trip(session) -> None:
    doc = {"name": "MV Test", "scale": 100, "targets": []}
    vessel = vessels.create_vessel(session, "MV Test", doc, scale=100, targets=[
        ("cube_fwd", "cuboid", {"-x-y-z": [0.51, -0.04, 0.10], "+x+y+z": [0.59, 0.04, 0.18]}),
        ("bridge", "points", {"top": [-0.85, 0.19, 0.26]}),
    ])
    session.expire_all()
    back = vessels.get_vessel(session, vessel.id)
    assert back.scale == 100.0 and back.vessel_json == doc
    assert [(t.name, t.kind) for t in back.targets] == [("cube_fwd", "cuboid"),
                                                        ("bridge", "points")]
    assert back.targets[0].points["+x+y+z"] == [0.59, 0.04, 0.18]
    assert vessels.get_vessel_by_name(session, "MV Test").id == vessel.id


def test_target_kind_is_checked_by_the_database(session) -> None:
    vessel = vessels.create_vessel(session, "V", {})
    with pytest.raises(IntegrityError):
        vessels.add_target(session, vessel.id, "t", "sphere", {})


def test_source_round_trip_and_status(session, source_id: int) -> None:
    source = sources.get_source(session, source_id)
    assert (source.kind, source.uri, source.status, source.seed) == (
        "recording", "/videos/run1.mp4", "new", None)
    sources.set_source_status(session, source_id, "ready")
    assert _fresh(session, source).status == "ready"
    with pytest.raises(ValueError, match="source status"):
        sources.set_source_status(session, source_id, "exploded")
    assert [s.id for s in sources.list_sources(session, berth_id=source.berth_id)] == [source_id]
    assert sources.list_sources(session, berth_id=source.berth_id + 1) == []


def test_berth_with_sources_cannot_be_deleted_but_source_deletion_cascades(
        session, source_id: int) -> None:
    from vesselmotion.db.repositories.samples import count_samples, insert_samples

    berth_id = sources.get_source(session, source_id).berth_id
    insert_samples(session, source_id, [(0, 0.0, 0, 0, 0, 0, 0, 0, 0.1, 8, "ok")])
    jobs.create_job(session, source_id)
    nested = session.begin_nested()
    with pytest.raises(IntegrityError):
        berths.delete_berth(session, berth_id)
    nested.rollback()
    assert sources.delete_source(session, source_id)
    session.expire_all()
    assert count_samples(session, source_id) == 0
    assert jobs.list_jobs(session, source_id) == []
    assert berths.delete_berth(session, berth_id)
    assert berths.get_berth(session, berth_id) is None


def test_job_life_cycle(session, source_id: int) -> None:
    job = jobs.create_job(session, source_id, frames_total=1000)
    assert job.status == "queued" and job.frames_done == 0 and job.frames_lost == 0
    jobs.start_job(session, job.id, now=T0)
    jobs.record_progress(session, job.id, frames_done=400, frames_lost=3, fps=61.5)
    jobs.finish_job(session, job.id, "failed", error="video ended early", now=T0 + timedelta(1))
    back = _fresh(session, job)
    assert (back.status, back.frames_done, back.frames_lost, back.fps, back.error) == (
        "failed", 400, 3, 61.5, "video ended early")
    assert back.started_at == T0 and back.finished_at == T0 + timedelta(days=1)
    with pytest.raises(ValueError, match="finished job"):
        jobs.finish_job(session, job.id, "running")
    with pytest.raises(LookupError):
        jobs.start_job(session, 12345)


def test_ranges_cover_the_frames_exactly(session, source_id: int) -> None:
    job = jobs.create_job(session, source_id, frames_total=1050)
    ranges = jobs.create_ranges(session, job.id, 1050, 500)
    assert [(r.start_frame, r.end_frame) for r in ranges] == [(0, 500), (500, 1000),
                                                              (1000, 1050)]
    assert jobs.create_ranges(session, jobs.create_job(session, source_id).id, 0, 500) == []


def test_ranges_are_leased_once_and_reclaimed_after_expiry(session, source_id: int) -> None:
    job = jobs.create_job(session, source_id)
    jobs.create_ranges(session, job.id, 300, 100)
    a = jobs.claim_range(session, job.id, "worker-a", lease_s=60, now=T0)
    b = jobs.claim_range(session, job.id, "worker-b", lease_s=60, now=T0)
    c = jobs.claim_range(session, job.id, "worker-c", lease_s=60, now=T0)
    assert [r.start_frame for r in (a, b, c)] == [0, 100, 200]
    assert jobs.claim_range(session, job.id, "worker-d", lease_s=60, now=T0) is None
    assert jobs.finish_range(session, a.id, "worker-a")
    assert jobs.renew_lease(session, b.id, "worker-b", 60, now=T0 + timedelta(seconds=30))
    # c's worker died: 61 s later its range is free again; b's renewed lease still holds.
    later = T0 + timedelta(seconds=61)
    again = jobs.claim_range(session, job.id, "worker-d", lease_s=60, now=later)
    assert (again.id, again.lease_owner, again.attempts) == (c.id, "worker-d", 2)
    assert not jobs.finish_range(session, c.id, "worker-c")  # lost its lease
    assert not jobs.renew_lease(session, c.id, "worker-c", 60, now=later)
    assert jobs.claim_range(session, job.id, "worker-e", lease_s=60, now=later) is None


def test_alarm_state_is_checked_by_the_database(session, source_id: int) -> None:
    berth_id = sources.get_source(session, source_id).berth_id
    with pytest.raises(IntegrityError):
        alarms.record_event(session, alarms.EventSpec(
            berth_id, "surge", "normal", "panic", "peak_to_peak", 1.0, 1.0, 1.0, 600, 0.0, T0))


def test_webhook_subscriptions_match_berth_and_event_type(session) -> None:
    quay = berths.create_berth(session, "Q1")
    other = berths.create_berth(session, "Q2")
    everything = webhooks.create_subscription(session, "https://a.example/hook", "whsec_a")
    alarms_q1 = webhooks.create_subscription(session, "https://b.example/hook", "whsec_b",
                                             ["alarm.raised"], berth_id=quay.id)
    off = webhooks.create_subscription(session, "https://c.example/hook", "whsec_c")
    webhooks.set_active(session, off.id, False)
    ids = [s.id for s in webhooks.subscriptions_for(session, quay.id, "alarm.raised")]
    assert ids == [everything.id, alarms_q1.id]
    assert [s.id for s in webhooks.subscriptions_for(session, quay.id, "job.done")] == [
        everything.id]
    assert [s.id for s in webhooks.subscriptions_for(session, other.id, "alarm.raised")] == [
        everything.id]
    assert "whsec_a" not in repr(everything)


def test_users_and_api_keys(session) -> None:
    user = users.create_user(session, "  Alice@Example.ORG ", "argon2$hash", role="admin")
    assert user.email == "alice@example.org"
    assert users.get_user_by_email(session, "ALICE@example.org").id == user.id
    assert users.count_admins(session) == 1
    with pytest.raises(ValueError, match="role"):
        users.create_user(session, "bob@example.org", "h", role="root")
    key = users.create_api_key(session, user.id, "vm_ab12", "sha256$xyz", name="ci")
    found_key, owner = users.find_api_key(session, "vm_ab12")
    assert (found_key.id, owner.id, found_key.key_hash) == (key.id, user.id, "sha256$xyz")
    users.touch_api_key(session, key.id, at=T0)
    assert _fresh(session, key).last_used_at == T0
    users.set_user_active(session, user.id, False)
    assert users.find_api_key(session, "vm_ab12") is None  # a disabled user's keys stop
    users.set_user_active(session, user.id, True)
    assert users.revoke_api_key(session, key.id, at=T0)
    assert not users.revoke_api_key(session, key.id)
    assert users.find_api_key(session, "vm_ab12") is None
    assert [k.id for k in users.list_api_keys(session, user.id)] == [key.id]


def test_email_is_unique(session) -> None:
    users.create_user(session, "a@example.org", "h")
    with pytest.raises(IntegrityError):
        users.create_user(session, "A@example.org", "h")

"""Motion queries, statistics and spectra through HTTP, against the known synthetic record
(each motion a sine of known amplitude and period: tests/resources_support.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from resources_support import (AMPLITUDES, PERIODS_S, add_source, motion_values,  # noqa: F401
                               resource_api, sample_rows)

from vesselmotion.db.repositories import sources as source_repo

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

FPS = 25.0
HEAVE_A, HEAVE_T = AMPLITUDES[2], PERIODS_S[2]


@pytest.fixture
def record(resource_api):  # noqa: ANN001, ANN201, F811
    """(api, source id): 120 s at 25 Hz, frames 100-119 lost, frames 1000-1099 never stored;
    the vessel is a 1:100 model."""
    api = resource_api
    with api.session() as session:
        source_id = add_source(session, sample_rows(3000, lost=range(100, 120), hole=(1000, 1100)),
                               scale=100.0)
    return api, source_id


def _get(api, path: str, **params):  # noqa: ANN001, ANN202
    answer = api.client.get(path, params=params, headers=api.viewer)
    assert answer.status_code == 200, answer.text
    return answer.json()


def _segments(t: list, v: list) -> list[list[tuple[float, float]]]:
    out, run = [], []
    for ti, vi in zip(t, v):
        assert (ti is None) == (vi is None)
        if ti is None:
            out.append(run)
            run = []
        else:
            run.append((ti, vi))
    return out + [run]


def test_every_sample_comes_back_with_nulls_at_the_gaps(record) -> None:  # noqa: ANN001
    api, source_id = record
    body = _get(api, f"/api/v1/sources/{source_id}/motions", dofs="heave")
    assert list(body["series"]) == ["heave"] and body["series"]["heave"]["unit"] == "m"
    assert body["resolution"] == "raw" and body["n_samples"] == 2900
    runs = _segments(body["series"]["heave"]["t"], body["series"]["heave"]["values"])
    frames = [[round(t * FPS) for t, _ in run] for run in runs]
    assert frames == [list(range(0, 100)), list(range(120, 1000)), list(range(1100, 3000))]
    t = np.array([t for run in runs for t, _ in run])
    values = np.array([v for run in runs for _, v in run])
    np.testing.assert_allclose(values, motion_values(t)[:, 2], atol=1e-12)
    assert body["gaps"] == [{"t0_s": 99 / FPS, "t1_s": 120 / FPS},
                            {"t0_s": 999 / FPS, "t1_s": 1100 / FPS}]
    assert body["gaps_exact"] and body["gaps_total"] == 2


def test_points_downsample_each_motion_keeping_its_extremes(record) -> None:  # noqa: ANN001
    api, source_id = record
    body = _get(api, f"/api/v1/sources/{source_id}/motions", points=200)
    assert list(body["series"]) == ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    for k, (dof, series) in enumerate(body["series"].items()):
        kept = [v for v in series["values"] if v is not None]
        assert len(kept) <= 200
        everything = motion_values(np.array([f / FPS for f in range(3000)
                                             if not 100 <= f < 120 and not 1000 <= f < 1100]))
        assert max(kept) == everything[:, k].max() and min(kept) == everything[:, k].min()
        # The samples bounding each gap are kept: the line stops and resumes exactly there.
        t = series["t"]
        for edge_before, edge_after in ((99 / FPS, 120 / FPS), (999 / FPS, 1100 / FPS)):
            at = t.index(edge_before)
            assert t[at + 1] is None and t[at + 2] == edge_after


def test_prototype_scale_multiplies_lengths_and_times(record) -> None:  # noqa: ANN001
    api, source_id = record
    model = _get(api, f"/api/v1/sources/{source_id}/motions", dofs=["heave", "roll"], t1_s=2.0)
    proto = _get(api, f"/api/v1/sources/{source_id}/motions", dofs=["heave", "roll"], t1_s=20.0,
                 scale="prototype")
    assert proto["scale"] == "prototype (1:100 Froude)" and model["scale"] == "model"
    np.testing.assert_allclose(proto["series"]["heave"]["t"], np.array(model["series"]["heave"]["t"]) * 10)
    np.testing.assert_allclose(proto["series"]["heave"]["values"],
                               np.array(model["series"]["heave"]["values"]) * 100)
    assert proto["series"]["roll"]["values"] == model["series"]["roll"]["values"]


@pytest.mark.parametrize(("query", "where"), [
    ({"dofs": "bob"}, ["query", "dofs", 0]), ({"points": 3}, ["query", "points"]),
    ({"t0_s": 5, "t1_s": 5}, ["query", "t1_s"]), ({"t0_s": "nan"}, ["query", "t0_s"]),
    ({"scale": "full"}, ["query", "scale"]),
])
def test_bad_parameters_name_the_parameter(record, query, where) -> None:  # noqa: ANN001
    api, source_id = record
    answer = api.client.get(f"/api/v1/sources/{source_id}/motions", params=query,
                            headers=api.viewer)
    assert answer.status_code == 422
    assert any(e["loc"] == where for e in answer.json()["detail"]), answer.json()


def test_a_berth_answers_for_each_source_with_samples_in_the_range(record) -> None:  # noqa: ANN001
    api, source_id = record
    with api.session() as session:
        berth_id = source_repo.get_source(session, source_id).berth_id
        later = add_source(session, sample_rows(100, t0_s=500.0), berth_id=berth_id)
        add_source(session, berth_id=berth_id)  # no samples at all
    body = _get(api, f"/api/v1/berths/{berth_id}/motions", points=50, dofs="yaw", t1_s=600)
    assert [s["source_id"] for s in body["sources"]] == [later, source_id]
    only_later = _get(api, f"/api/v1/berths/{berth_id}/motions", dofs="yaw", t0_s=450)
    assert [s["source_id"] for s in only_later["sources"]] == [later]
    assert api.client.get("/api/v1/berths/99/motions", headers=api.viewer).status_code == 404
    assert api.client.get("/api/v1/sources/99/motions", headers=api.viewer).status_code == 404


def test_statistics_per_window_match_the_sine(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    with api.session() as session:
        # 90 s of heave = 10 whole periods; frames 2250.. (the third window) all lost.
        source_id = add_source(session, sample_rows(3375, lost=range(2250, 3375)))
    body = _get(api, f"/api/v1/sources/{source_id}/statistics", window_s=45, dofs="heave")
    assert body["units"] == {"heave": "m"} and body["window_s"] == 45
    assert [(w["t0_s"], w["n_samples"]) for w in body["windows"]] == [(0, 1125), (45, 1125),
                                                                       (90, 1125)]
    for window in body["windows"][:2]:
        heave = window["dofs"]["heave"]
        assert heave["n_valid"] == 1125
        assert heave["max"] == pytest.approx(HEAVE_A, rel=1e-3)
        assert heave["min"] == pytest.approx(-HEAVE_A, rel=1e-3)
        assert heave["peak_to_peak"] == pytest.approx(2 * HEAVE_A, rel=1e-3)
        assert heave["rms"] == pytest.approx(HEAVE_A / math.sqrt(2), rel=1e-3)
        assert heave["significant_amplitude"] == pytest.approx(math.sqrt(2) * HEAVE_A, rel=1e-3)
        assert abs(heave["mean"]) < 1e-6 and heave["zero_to_peak"] == pytest.approx(HEAVE_A, rel=1e-3)
    lost = body["windows"][2]["dofs"]["heave"]
    assert lost["n_valid"] == 0 and lost["max"] is None and lost["rms"] is None
    whole = _get(api, f"/api/v1/sources/{source_id}/statistics", dofs="heave", t1_s=90)
    assert len(whole["windows"]) == 1 and whole["windows"][0]["n_samples"] == 2250
    with api.session() as session:
        berth_id = source_repo.get_source(session, source_id).berth_id
        add_source(session, berth_id=berth_id)  # no samples: left out
    berth = _get(api, f"/api/v1/berths/{berth_id}/statistics", dofs="heave", t1_s=45)
    assert [s["source_id"] for s in berth["sources"]] == [source_id]
    assert berth["sources"][0]["windows"] == [{**body["windows"][0], "t1_s": 45.0}]
    too_many = api.client.get(f"/api/v1/sources/{source_id}/statistics",
                              params={"window_s": 0.001}, headers=api.viewer)
    assert too_many.status_code == 422 and "more than 10000" in too_many.json()["detail"]


def test_the_spectrum_peaks_at_the_sines_period(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    with api.session() as session:
        source_id = add_source(session, sample_rows(int(900 * FPS)))
    body = _get(api, f"/api/v1/sources/{source_id}/spectrum", dofs=["heave", "roll"], segment_s=90)
    heave = body["dofs"]["heave"]
    assert heave["unit"] == "m²/Hz" and heave["df_hz"] == pytest.approx(1 / 90)
    assert heave["peak_period_s"] == pytest.approx(HEAVE_T)
    # Parseval: the area under a sine's spectrum is its variance A²/2.
    assert heave["m0"] == pytest.approx(HEAVE_A ** 2 / 2, rel=0.02)
    assert heave["significant_amplitude"] == pytest.approx(math.sqrt(2) * HEAVE_A, rel=0.01)
    assert body["dofs"]["roll"]["peak_period_s"] == pytest.approx(PERIODS_S[3], rel=0.05)
    assert [b["name"] for b in heave["bands"]] == ["very_low", "long_wave", "wind_wave"]
    with api.session() as session:
        short = add_source(session, sample_rows(5))
    refused = api.client.get(f"/api/v1/sources/{short}/spectrum", headers=api.viewer)
    assert refused.status_code == 422 and refused.json()["detail"].startswith("surge:")

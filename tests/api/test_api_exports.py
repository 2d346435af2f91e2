"""Raw exports: the motions CSV (formats.md, read back with the formats reader), Parquet
and JSON; every stored row once, in order, across pages; Froude scale on request."""

from __future__ import annotations

import io

import numpy as np
import pyarrow.parquet as pq
import pytest
from resources_support import add_source, motion_values, resource_api, sample_rows  # noqa: F401

from vesselmotion.api.routers import exports as exports_router
from vesselmotion.formats.motions import read_motions

pytestmark = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)

FPS = 25.0


@pytest.fixture
def record(resource_api, monkeypatch):  # noqa: ANN001, ANN201, F811
    """(api, source id, rows): 40 s, frames 30-39 lost, 500-549 never stored; pages of 64
    rows, so that an export spans many queries."""
    monkeypatch.setattr(exports_router, "EXPORT_PAGE_ROWS", 64)
    rows = sample_rows(1000, lost=range(30, 40), hole=(500, 550))
    with resource_api.session() as session:
        source_id = add_source(session, rows, scale=100.0)
    return resource_api, source_id, rows


def _frames(rows: list[tuple]) -> list[int]:
    return [r[0] for r in rows]


def test_the_csv_is_the_motions_file_with_every_row_once(record) -> None:  # noqa: ANN001
    api, source_id, rows = record
    answer = api.client.get(f"/api/v1/sources/{source_id}/motions.csv", headers=api.viewer)
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/csv")
    assert "attachment" in answer.headers["content-disposition"]
    lines = answer.text.splitlines()
    assert lines[0] == f"# source_id: {source_id}" and lines[1].startswith("# source: run ")
    assert sum(line.startswith("t,frame,") for line in lines) == 1
    series = read_motions(io.StringIO(answer.text))
    assert series.frame.tolist() == _frames(rows)
    ok = series.ok
    assert series.status[30:40] == ("lost",) * 10 and np.all(np.isnan(series.motions[~ok]))
    # 1 nm and 1e-7 deg are written.
    np.testing.assert_allclose(series.motions[ok], motion_values(series.t_s[ok]), atol=1e-6)


def test_a_prototype_csv_says_so_and_is_scaled(record) -> None:  # noqa: ANN001
    api, source_id, rows = record
    answer = api.client.get(f"/api/v1/sources/{source_id}/motions.csv",
                            params={"scale": "prototype", "t0_s": 100.0, "t1_s": 200.0},
                            headers=api.viewer)
    assert "# scale: prototype (1:100 Froude)" in answer.text.splitlines()
    series = read_motions(io.StringIO(answer.text))
    # Prototype [100, 200) s = model [10, 20) s = frames 250..499.
    assert series.frame.tolist() == list(range(250, 500))
    np.testing.assert_allclose(series.t_s, np.arange(250, 500) / FPS * 10)
    model = motion_values(np.arange(250, 500) / FPS)
    np.testing.assert_allclose(series.motions[:, :3], model[:, :3] * 100, atol=1e-6)
    np.testing.assert_allclose(series.motions[:, 3:], model[:, 3:], atol=1e-6)


def test_parquet_holds_the_same_rows_with_nulls(record) -> None:  # noqa: ANN001
    api, source_id, rows = record
    answer = api.client.get(f"/api/v1/sources/{source_id}/motions.parquet", headers=api.viewer)
    assert answer.status_code == 200
    assert answer.headers["content-type"] == "application/vnd.apache.parquet"
    table = pq.read_table(io.BytesIO(answer.content))
    assert table.column_names == ["t", "frame", "surge", "sway", "heave", "roll", "pitch", "yaw",
                                  "rms_px", "n_points", "status"]
    assert table.column("frame").to_pylist() == _frames(rows)
    heave = table.column("heave").to_pylist()
    assert heave[30:40] == [None] * 10
    t = np.array(table.column("t").to_pylist())
    good = [i for i, v in enumerate(heave) if v is not None]
    np.testing.assert_allclose(np.array(heave)[good].astype(float), motion_values(t[good])[:, 2])
    meta = table.schema.metadata
    assert meta[b"scale"] == b"model" and meta[b"source_id"] == str(source_id).encode()
    assert pq.ParquetFile(io.BytesIO(answer.content)).num_row_groups > 1  # written page by page


def test_json_export_and_its_limit(record, monkeypatch) -> None:  # noqa: ANN001
    api, source_id, rows = record
    body = api.client.get(f"/api/v1/sources/{source_id}/motions.json", headers=api.viewer).json()
    assert body["frame"] == _frames(rows) and body["heave"][30] is None
    assert body["meta"]["source_id"] == source_id
    monkeypatch.setattr(exports_router, "MAX_JSON_ROWS", 10)
    refused = api.client.get(f"/api/v1/sources/{source_id}/motions.json", headers=api.viewer)
    assert refused.status_code == 422 and "motions.parquet" in refused.json()["detail"]


def test_an_empty_source_exports_a_header_only(resource_api) -> None:  # noqa: ANN001, F811
    api = resource_api
    with api.session() as session:
        source_id = add_source(session)
    text = api.client.get(f"/api/v1/sources/{source_id}/motions.csv", headers=api.viewer).text
    assert text.splitlines()[-1].startswith("t,frame,surge")
    parquet = api.client.get(f"/api/v1/sources/{source_id}/motions.parquet", headers=api.viewer)
    assert pq.read_table(io.BytesIO(parquet.content)).num_rows == 0
    for suffix in ("csv", "parquet", "json"):
        assert api.client.get(f"/api/v1/sources/99/motions.{suffix}",
                              headers=api.viewer).status_code == 404

"""``/api/v1/analysis/*``: the analysis tools on uploaded files or stored sources (viewer role).

All are ``POST`` with a multipart body (they compute, they store nothing) and answer JSON
in SI units (m, deg, s, Hz) — the same dicts as the CLI's ``--json``
(analysis/report_json.py); ``figures=true`` adds Plotly figure dicts under ``"figures"``
(draw with ``Plotly.newPlot(div, f.data, f.layout)``).

- ``POST /analysis/compare``: ``reference`` (file, the reference CSV of
  docs/formats-analysis.md) and either ``motions`` (file, a motions CSV/JSON) or
  ``source_id``; options ``dofs`` (comma-separated), ``length_unit``, ``angle_unit``,
  ``time_unit``, ``reference_scale`` (model|prototype), ``scale`` (N), ``signs``
  ("sway=-1,yaw=-1"), ``lag_s``, ``drift_ppm``, ``estimate_drift`` (default true),
  ``max_lag_s``.
- ``POST /analysis/repeatability``: ``runs`` (two or more files) and/or ``source_ids``
  ("3,4,5"); ``dofs``, ``estimate_drift`` (default false).
- ``POST /analysis/verification``: ``pairs`` (file, the pairs CSV) and the motions files it
  names as ``motions`` (several files, matched by file name); a pairs row may name a stored
  source as ``source:ID`` instead; ``scale``, ``criterion_m``.
- ``POST /analysis/ukc``: ``motions`` (file) or ``source_id``; ``depth_m``, ``draft_m``,
  ``length_m``, ``beam_m`` (required), ``kg_m``, ``lcg_m``, ``bilge_radius_m``; the tide as
  ``tide_m`` (a constant level) or ``tide`` (a levels CSV file); ``threshold_m``.

Bad files -> 422 naming the file, line and column; analyses that cannot be done (no
overlap, too short) -> 422 with the reason; an unknown source -> 404.
"""

from __future__ import annotations

import io
from pathlib import PurePath
from typing import Annotated

import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, UploadFile
from sqlalchemy.orm import Session

from ...analysis.align import AlignOptions
from ...analysis.compare import CompareOptions, compare
from ...analysis.errors import AnalysisError
from ...analysis.figures import comparison_figures, repeatability_figure, verification_figures
from ...analysis.repeatability import aligned_on_first, repeatability
from ...analysis.figures import ukc_figure
from ...analysis.report_json import clean, comparison_to_dict, repeatability_to_dict, ukc_to_dict, verification_to_dict
from ...analysis.ukc import HullGeometry, UkcInputs, tide_at, ukc
from ...analysis.verification_report import PROTOTYPE_CRITERION_M, StaticMeasurement, static_displacement, \
    verification_rows
from ...db.repositories.samples import samples_in_range
from ...db.repositories.sources import get_source
from ...errors import FormatError
from ...formats.levels import read_levels
from ...formats.motions import read_motions
from ...formats.reference import ReferenceOptions, parse_signs, read_reference
from ...formats.verification_pairs import parse_pairs
from ...motion.series import DOFS, MotionSeries
from ..access import ViewerDep
from ..deps import SessionDep
from ..job_schemas import API_PREFIX

__all__ = ["router"]

router = APIRouter(prefix=f"{API_PREFIX}/analysis", tags=["analysis"])

OptStr = Annotated[str | None, Form()]
OptFloat = Annotated[float | None, Form()]


def _text_file(upload: UploadFile, field: str) -> io.StringIO:
    """The upload as a named text stream (name = the client's file name, for error messages)."""
    name = PurePath(upload.filename or field).name
    try:
        text = upload.file.read().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(name, "", f"UTF-8 text, got undecodable bytes at offset {exc.start}") from None
    stream = io.StringIO(text)
    stream.name = name
    return stream


def _source_series(session: Session, source_id: int) -> MotionSeries:
    if get_source(session, source_id) is None:
        raise HTTPException(404, f"source {source_id} does not exist")
    series = samples_in_range(session, source_id)
    if len(series) == 0:
        raise HTTPException(422, f"source {source_id} has no measured samples yet")
    return series


def _dofs(text: str | None) -> tuple[str, ...] | None:
    if not text:
        return None
    names = tuple(d.strip() for d in text.split(",") if d.strip())
    bad = [d for d in names if d not in DOFS]
    if bad:
        raise HTTPException(422, f"dofs: unknown {', '.join(bad)}; use {', '.join(DOFS)}")
    return names


def _ids(text: str | None) -> list[int]:
    try:
        return [int(v) for v in (text or "").split(",") if v.strip()]
    except ValueError:
        raise HTTPException(422, f"source_ids: comma-separated integers, got {text!r}") from None


class _Unprocessable:
    """Context manager: an AnalysisError becomes a 422 with its message."""

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, err, tb) -> bool:  # noqa: ANN001
        if isinstance(err, AnalysisError):
            raise HTTPException(422, str(err)) from None
        return False


@router.post("/compare")
def compare_endpoint(
    principal: ViewerDep, session: SessionDep,
    reference: Annotated[UploadFile, File(description="reference CSV")],
    motions: Annotated[UploadFile | None, File(description="motions CSV or JSON")] = None,
    source_id: Annotated[int | None, Form()] = None,
    dofs: OptStr = None, length_unit: OptStr = None, angle_unit: OptStr = None, time_unit: OptStr = None,
    reference_scale: OptStr = None, scale: OptFloat = None, signs: OptStr = None, lag_s: OptFloat = None,
    drift_ppm: OptFloat = None, estimate_drift: Annotated[bool, Form()] = True, max_lag_s: OptFloat = None,
    figures: Annotated[bool, Form()] = False,
) -> dict:
    """Compare motions (a file or a stored source) with a reference system's record."""
    if (motions is None) == (source_id is None):
        raise HTTPException(422, "give either a motions file or a source_id (one of them)")
    measured = read_motions(_text_file(motions, "motions")) if motions is not None else _source_series(session, source_id)
    ref_opts = ReferenceOptions(length_unit, angle_unit, time_unit, reference_scale, None,
                                parse_signs(signs, "signs", "") if signs else None)
    ref = read_reference(_text_file(reference, "reference"), ref_opts)
    align = AlignOptions(max_lag_s=max_lag_s, estimate_drift=estimate_drift, lag_s=lag_s,
                         drift=None if drift_ppm is None else drift_ppm * 1e-6)
    with _Unprocessable():
        cmp = compare(measured, ref, CompareOptions(dofs=_dofs(dofs), align=align, scale=scale))
    body = comparison_to_dict(cmp)
    if figures:
        body["figures"] = clean(comparison_figures(cmp))
    return body


@router.post("/repeatability")
def repeatability_endpoint(
    principal: ViewerDep, session: SessionDep,
    runs: Annotated[list[UploadFile] | None, File(description="motions files of the runs")] = None,
    source_ids: OptStr = None, dofs: OptStr = None,
    estimate_drift: Annotated[bool, Form()] = False, figures: Annotated[bool, Form()] = False,
) -> dict:
    """Per-DOF resolution (mean pairwise RMSE) of repeated runs: files and/or stored sources."""
    series, labels = [], []
    for upload in runs or []:
        stream = _text_file(upload, "run")
        series.append(read_motions(stream))
        labels.append(stream.name)
    for sid in _ids(source_ids):
        series.append(_source_series(session, sid))
        labels.append(f"source {sid}")
    with _Unprocessable():
        result = repeatability(series, _dofs(dofs), AlignOptions(estimate_drift=estimate_drift))
    body = repeatability_to_dict(result, labels)
    if figures:
        values = [np.where(s.ok[:, None], s.motions, np.nan) for s in series]
        body["figures"] = clean([repeatability_figure(aligned_on_first(series, result), values, result, labels)])
    return body


@router.post("/verification")
def verification_endpoint(
    principal: ViewerDep, session: SessionDep,
    pairs: Annotated[UploadFile, File(description="pairs CSV")],
    motions: Annotated[list[UploadFile] | None, File(description="the motions files the pairs name")] = None,
    scale: OptFloat = None, criterion_m: Annotated[float, Form()] = PROTOTYPE_CRITERION_M,
    figures: Annotated[bool, Form()] = False,
) -> dict:
    """The static verification table from a pairs file and the motions files it names."""
    pairs_stream = _text_file(pairs, "pairs")
    spec = parse_pairs(pairs_stream.read(), pairs_stream.name)
    files = {}
    for upload in motions or []:
        stream = _text_file(upload, "motions")
        files[stream.name] = stream
    loaded: dict[str, MotionSeries] = {}
    measurements = []
    for row in spec.rows:
        key = row.motions.as_posix()
        if key not in loaded:
            loaded[key] = _pair_series(session, spec.source, row, files)
        with _Unprocessable():
            value, spread, n = static_displacement(loaded[key], row.start_s, row.end_s)
        measurements.append(StaticMeasurement(f"{row.motions.name} (line {row.line})", row.known, value, spread, n))
    n_scale = scale if scale is not None else spec.scale
    with _Unprocessable():
        rows = verification_rows(measurements, n_scale, criterion_m)
    body = verification_to_dict(rows, n_scale, criterion_m)
    if figures:
        body["figures"] = clean(verification_figures(rows, criterion_m))
    return body


@router.post("/ukc")
def ukc_endpoint(
    principal: ViewerDep, session: SessionDep,
    depth_m: Annotated[float, Form()], draft_m: Annotated[float, Form()],
    length_m: Annotated[float, Form()], beam_m: Annotated[float, Form()],
    motions: Annotated[UploadFile | None, File(description="motions CSV or JSON")] = None,
    source_id: Annotated[int | None, Form()] = None,
    tide: Annotated[UploadFile | None, File(description="levels CSV")] = None, tide_m: OptFloat = None,
    kg_m: OptFloat = None, lcg_m: Annotated[float, Form()] = 0.0, bilge_radius_m: Annotated[float, Form()] = 0.0,
    threshold_m: OptFloat = None, figures: Annotated[bool, Form()] = False,
) -> dict:
    """Under-keel clearance of motions (a file or a stored source) with the berth's depth and the tide."""
    if (motions is None) == (source_id is None):
        raise HTTPException(422, "give either a motions file or a source_id (one of them)")
    if (tide is None) == (tide_m is None):
        raise HTTPException(422, "give the tide either as tide_m (a level above chart datum, m) or as a tide "
                                 "levels CSV file (one of them)")
    series = read_motions(_text_file(motions, "motions")) if motions is not None else _source_series(session, source_id)
    with _Unprocessable():
        inputs = UkcInputs(depth_m, draft_m, HullGeometry(length_m, beam_m, kg_m, lcg_m, bilge_radius_m))
        level = tide_m if tide is None else tide_at(series.t_s, *read_levels(_text_file(tide, "tide")))
        result = ukc(series.t_s, np.where(series.ok[:, None], series.motions, np.nan), inputs, level)
    body = ukc_to_dict(result, threshold_m)
    if figures:
        body["figures"] = clean([ukc_figure(result, threshold_m)])
    return body


def _pair_series(session: Session, source: str, row, files: dict) -> MotionSeries:  # noqa: ANN001
    name = row.motions.name
    if name.startswith("source:"):
        try:
            return _source_series(session, int(name.split(":", 1)[1]))
        except ValueError:
            raise FormatError(source, f"line {row.line} column motions", f"source:ID with an integer ID, got {name!r}") from None
    if name not in files:
        raise HTTPException(422, f"{source}: line {row.line} names {name!r}, which was not uploaded as a motions file "
                                 f"(uploaded: {', '.join(sorted(files)) or 'none'})")
    stream = files[name]
    stream.seek(0)
    return read_motions(stream)

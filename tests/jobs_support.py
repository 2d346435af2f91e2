"""Shared pieces of the processing-service tests (recordings, jobs, workers).

``cube_clip`` is the session's ``small_clip`` with the vessel reduced to its two cubes (the
source study's set-up): the bridge's mesh is a file next to vessel.json, which a vessel
stored in the database does not carry, so the CLI and the service are both given the same
cubes-only vessel. ``cube_clip.cli`` is the CLI's result on it, run once per session.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vesselmotion.bench.accuracy import ClipFiles
from vesselmotion.cli import main
from vesselmotion.db.repositories import berths, cameras, vessels
from vesselmotion.db.session import session_scope
from vesselmotion.formats.motions import read_motions
from vesselmotion.motion.series import MotionSeries


@dataclass(frozen=True)
class CubeClip:
    """The clip's files (cubes-only vessel and seed), its truth, and the CLI's motions."""

    files: ClipFiles
    vessel_json: dict
    seed_json: dict
    camera_json: dict
    cli: MotionSeries
    truth: MotionSeries

    @property
    def video(self) -> Path:
        return self.files.video


@pytest.fixture(scope="session")
def cube_clip(small_clip: ClipFiles, tmp_path_factory: pytest.TempPathFactory) -> CubeClip:
    folder = tmp_path_factory.mktemp("cube_clip")
    vessel = json.loads(small_clip.vessel.read_text())
    vessel["targets"] = [t for t in vessel["targets"] if t["kind"] == "cuboid"]
    seed = json.loads(small_clip.seed.read_text())
    seed["targets"] = {name: pts for name, pts in seed["targets"].items()
                       if name in {t["name"] for t in vessel["targets"]}}
    (folder / "vessel.json").write_text(json.dumps(vessel))
    (folder / "seed.json").write_text(json.dumps(seed))
    out = folder / "cli.csv"
    result = CliRunner().invoke(main, [
        "process", str(small_clip.video), "--camera", str(small_clip.camera),
        "--vessel", str(folder / "vessel.json"), "--seed", str(folder / "seed.json"),
        "--out", str(out), "--quiet"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return CubeClip(small_clip, vessel, seed, json.loads(small_clip.camera.read_text()),
                    read_motions(out), read_motions(small_clip.truth))


def add_site(sessions, clip: CubeClip, camera_json: dict | None = None) -> dict[str, int]:  # noqa: ANN001
    """A berth, a calibrated camera and the cubes-only vessel; their ids as form fields."""
    with session_scope(sessions) as session:
        berth = berths.create_berth(session, "Quay 1")
        camera = cameras.create_camera(session, berth.id, "cam A")
        cameras.add_calibration(session, camera.id, camera_json or clip.camera_json)
        vessel = vessels.create_vessel(session, "model", clip.vessel_json, scale=100)
        return {"berth_id": berth.id, "camera_id": camera.id, "vessel_id": vessel.id}


def upload(client, path: Path, fields: dict, filename: str | None = None):  # noqa: ANN001, ANN201
    """POST the file and form fields to /api/v1/recordings; the response."""
    with path.open("rb") as handle:
        return client.post("/api/v1/recordings", data={k: str(v) for k, v in fields.items()},
                           files={"file": (filename or path.name, handle, "application/octet-stream")})


def max_differences(a: MotionSeries, b: MotionSeries, frames: slice = slice(None)) -> tuple[float, float]:
    """Largest |a - b| over the frames: (metres, degrees); NaN where either is unmeasured."""
    d = np.abs(a.motions[frames] - b.motions[frames])
    return float(np.nanmax(d[:, :3], initial=0.0)), float(np.nanmax(d[:, 3:], initial=0.0))


def rmse(a: MotionSeries, truth: MotionSeries) -> np.ndarray:
    """RMSE per DOF (6,) of a series against the truth, frame for frame."""
    return np.sqrt(np.nanmean((a.motions - truth.motions) ** 2, axis=0))

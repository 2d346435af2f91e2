"""Service-rate benchmark: a 1080p recording through the service against the CLI (a script).

Renders (or reuses) a 10 s 1080p clip of the synthetic study scene (crf 20), then, in
rounds, runs ``vesselmotion process`` on it and uploads it through the API (in this
process) to real Celery workers that measure it into a throwaway PostgreSQL schema over
Redis. Three sets of workers stand by, each on its own Redis database so a job reaches
only its set, and idle while another runs:

- "1 worker": one worker process of concurrency 1 (the job as one range, then as two);
- "2 workers": two worker processes of concurrency 1 (the job as two ranges);
- "1 worker x2": one worker process of concurrency 2 (the job as two ranges).

Every round also runs two CLIs side by side: their total over one CLI's rate is what two
processes can get out of this machine at all (one pipeline already keeps more than one
core busy with OpenCV's and FFmpeg's threads). Interleaving the CLI and the service runs
in every round keeps the figures comparable on a
machine whose other load comes and goes; each figure is the median over the rounds, and
each ratio the median of the rounds' ratios. Frames/s are frames over the job's processing
time (the first worker's start to the last range done, from the job row: the CLI's own
figure excludes its start-up too); "end to end" adds the upload, probe, queueing and the
workers' pick-up. Both the CLI and the service are given the clip's two cubes only (the
study's set-up): the bridge's mesh file is not something a vessel in the database carries.

    .venv/bin/python benchmarks/service_rate.py [--clip DIR] [--rounds 3]
        [--postgres-url URL] [--redis-url redis://127.0.0.1:6379/13]

PostgreSQL also comes from VM_BENCH_POSTGRES_URL or VM_TEST_POSTGRES_URL; Redis from
VM_BENCH_REDIS_URL: its database and the two below it (13, 12, 11 by default; not the
tests' 15) are flushed. Targets: one worker >= 80 % of the CLI; two workers >= 1.6x one.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import redis
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text

from vesselmotion.api.app import create_app
from vesselmotion.bench.accuracy import ClipFiles
from vesselmotion.db import migrate
from vesselmotion.db.repositories import berths, cameras, jobs, vessels
from vesselmotion.db.session import session_scope
from vesselmotion.settings import load_settings
from vesselmotion.workers.celery_app import create_celery
from vesselmotion.workers.health import queue_status

DEFAULT_POSTGRES = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
DEFAULT_REDIS = "redis://127.0.0.1:6379/13"
TARGET_ONE_WORKER = 0.80
TARGET_TWO_WORKERS = 1.6

LANES = (("1 worker", 1, 1), ("2 workers", 2, 1), ("1 worker x2", 1, 2))  # processes, concurrency
RUNS = (("1 worker", 1), ("1 worker", 2), ("2 workers", 2), ("1 worker x2", 2))  # lane, ranges


@dataclass(frozen=True)
class Clip(ClipFiles):
    """The rendered clip's files (as ``vesselmotion synth`` writes them), with a cubes-only
    vessel and seed next to them."""

    @property
    def vessel(self) -> Path:
        return self.folder / "vessel_cubes.json"

    @property
    def seed(self) -> Path:
        return self.folder / "seed_cubes.json"


def ensure_clip(folder: Path) -> Clip:
    """Render the 1080p clip into ``folder`` unless it is there; write the cubes-only files."""
    if not (folder / "video.mp4").is_file():
        from vesselmotion.synth.presets import default_scene
        from vesselmotion.synth.render import RenderOptions
        from vesselmotion.synth.writer import render_clip

        print(f"rendering the 1080p clip into {folder} (about 30 s)...", flush=True)
        render_clip(default_scene((1920, 1080)), folder, duration_s=10.0, fps=25.0,
                    options=RenderOptions(crf=20))
    vessel = json.loads((folder / "vessel.json").read_text())
    vessel["targets"] = [t for t in vessel["targets"] if t["kind"] == "cuboid"]
    seed = json.loads((folder / "seed.json").read_text())
    names = {t["name"] for t in vessel["targets"]}
    seed["targets"] = {k: v for k, v in seed["targets"].items() if k in names}
    (folder / "vessel_cubes.json").write_text(json.dumps(vessel))
    (folder / "seed_cubes.json").write_text(json.dumps(seed))
    return Clip(folder)


def cli_rates(clip: Clip, out_dir: Path, copies: int = 1) -> list[float]:
    """Frames/s that ``vesselmotion process`` reports (decoding and measuring, no start-up),
    for ``copies`` processes run side by side on the same clip."""
    runs = []
    for i in range(copies):
        command = [str(Path(sys.executable).with_name("vesselmotion")), "process", str(clip.video),
                   "--camera", str(clip.camera), "--vessel", str(clip.vessel),
                   "--seed", str(clip.seed), "--out", str(out_dir / f"cli{i}.csv"), "--quiet"]
        runs.append(subprocess.Popen(command, stdout=subprocess.PIPE, text=True))
    rates = []
    for run in runs:
        output, _ = run.communicate()
        found = re.search(r"\(([\d.]+) frames/s\)", output)
        if run.returncode != 0 or found is None:
            raise RuntimeError(f"the CLI failed (status {run.returncode}): {output!r}")
        rates.append(float(found.group(1)))
    return rates


@contextlib.contextmanager
def pg_schema(base_url: str) -> Iterator[str]:
    """A fresh PostgreSQL schema (dropped afterwards); its URL."""
    schema = f"bench_{uuid.uuid4().hex[:10]}"
    admin = create_engine(base_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f"CREATE SCHEMA {schema}"))
    sep = "&" if "?" in base_url else "?"
    try:
        yield f"{base_url}{sep}options={quote(f'-csearch_path={schema}')}"
    finally:
        with admin.connect() as connection:
            connection.execute(text(f"DROP SCHEMA IF EXISTS {schema} CASCADE"))
        admin.dispose()


@contextlib.contextmanager
def workers(env: dict[str, str], count: int, concurrency: int, log_dir: Path,
            name: str) -> Iterator[None]:
    """``count`` celery worker processes, stopped (SIGTERM, then SIGKILL) afterwards."""
    celery = str(Path(sys.executable).with_name("celery"))
    procs = []
    for i in range(count):
        log = (log_dir / f"{name}-{i}.log").open("wb")
        procs.append((subprocess.Popen(
            [celery, "-A", "vesselmotion.workers.celery_app", "worker", "--loglevel", "WARNING",
             "--concurrency", str(concurrency), "--without-mingle", "--without-gossip",
             "-n", f"{name}-{i}@%h"], env=env, stdout=log, stderr=subprocess.STDOUT), log))
    try:
        yield
    finally:
        for proc, _ in procs:
            proc.terminate()
        for proc, log in procs:
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.close()


class Service:
    """The API (in this process) on PostgreSQL and Redis, with the clip's site stored."""

    def __init__(self, database_url: str, redis_url: str, data_dir: Path, clip: Clip,
                 site: str) -> None:
        migrate.upgrade(database_url)
        self.settings = load_settings(env_file=None, data_dir=data_dir, database_url=database_url,
                                      broker_url=redis_url)
        self.app = create_app(self.settings)
        self.client = TestClient(self.app)
        self.clip = clip
        self.env = {**{k: v for k, v in os.environ.items() if not k.startswith("VM_")},
                    "VM_DATA_DIR": str(data_dir), "VM_DATABASE_URL": database_url,
                    "VM_BROKER_URL": redis_url}
        with session_scope(self.app.state.sessions) as session:
            berth = berths.create_berth(session, f"quay of {site}")
            camera = cameras.create_camera(session, berth.id, "bench camera")
            cameras.add_calibration(session, camera.id, json.loads(clip.camera.read_text()))
            vessel = vessels.create_vessel(session, f"model of {site}",
                                           json.loads(clip.vessel.read_text()), scale=100)
            self.ids = {"berth_id": berth.id, "camera_id": camera.id, "vessel_id": vessel.id}

    def wait_for_workers(self, limit_s: float = 60.0) -> None:
        app = create_celery(self.settings)
        deadline = time.monotonic() + limit_s
        while (status := queue_status(app, 2.0)) != "ok":
            if time.monotonic() > deadline:
                raise RuntimeError(f"no worker answered: {status}")

    def run(self, ranges: int) -> tuple[float, float]:
        """Upload and wait for the job; (processing frames/s, end-to-end frames/s)."""
        t0 = time.perf_counter()
        with self.clip.video.open("rb") as handle:
            response = self.client.post(
                "/api/v1/recordings", files={"file": ("video.mp4", handle, "video/mp4")},
                data={**{k: str(v) for k, v in self.ids.items()},
                      "seed": self.clip.seed.read_text(), "ranges": str(ranges)})
        response.raise_for_status()
        job_id = response.json()["job_id"]
        while (job := self.client.get(f"/api/v1/jobs/{job_id}").json())["status"] in ("queued", "running"):
            time.sleep(0.1)
        end_to_end_s = time.perf_counter() - t0
        if job["status"] != "done":
            raise RuntimeError(f"job {job_id} ended {job['status']}: {job['error']}")
        with session_scope(self.app.state.sessions) as session:
            row = jobs.get_job(session, job_id)
            processing_s = (row.finished_at - row.started_at).total_seconds()
        return job["frames_done"] / processing_s, job["frames_done"] / end_to_end_s


def _lane_url(redis_url: str, offset: int) -> str:
    """The Redis URL ``offset`` databases below ``redis_url``'s."""
    base, _, db = redis_url.rpartition("/")
    return f"{base}/{int(db or 0) - offset}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clip", type=Path, default=Path(tempfile.gettempdir()) / "vm-bench-1080p")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--postgres-url", default=os.environ.get(
        "VM_BENCH_POSTGRES_URL", os.environ.get("VM_TEST_POSTGRES_URL", DEFAULT_POSTGRES)))
    parser.add_argument("--redis-url", default=os.environ.get("VM_BENCH_REDIS_URL", DEFAULT_REDIS))
    args = parser.parse_args()
    clip = ensure_clip(args.clip)
    with tempfile.TemporaryDirectory(prefix="vm-bench-") as tmp, pg_schema(args.postgres_url) as db_url, \
            contextlib.ExitStack() as stack:
        work = Path(tmp)
        lanes = {}
        for offset, (label, count, concurrency) in enumerate(LANES):
            url = _lane_url(args.redis_url, offset)
            redis.Redis.from_url(url).flushdb()
            lanes[label] = Service(db_url, url, work / "data", clip, site=label)
            stack.enter_context(workers(lanes[label].env, count, concurrency, work, f"lane{offset}"))
        for service in lanes.values():
            service.wait_for_workers()
        rounds = [_round(clip, work, lanes) for _ in range(args.rounds)]
    report(rounds)


def _round(clip: Clip, work: Path, lanes: dict[str, Service]) -> dict[str, tuple[float, float]]:
    """One CLI run and one job of each RUNS entry: {name: (frames/s, end-to-end frames/s)}."""
    out = {"CLI": (cli_rates(clip, work)[0], float("nan")),
           "2 CLIs side by side": (sum(cli_rates(clip, work, copies=2)), float("nan"))}
    for lane, ranges in RUNS:
        out[f"{lane}, {ranges} range{'s' if ranges > 1 else ''}"] = lanes[lane].run(ranges)
    print("  ".join(f"{name}: {rate:.1f}" for name, (rate, _) in out.items()), flush=True)
    return out


def report(rounds: list[dict[str, tuple[float, float]]]) -> None:
    """Medians over the rounds, and the median ratios against the targets."""
    def median(name: str, end_to_end: bool = False) -> float:
        return statistics.median(r[name][1 if end_to_end else 0] for r in rounds)

    def ratio(a: str, b: str) -> float:
        return statistics.median(r[a][0] / r[b][0] for r in rounds)

    print(f"\nmedians of {len(rounds)} rounds (frames/s; end to end in brackets):")
    for name in rounds[0]:
        e2e = "" if "CLI" in name else f"  ({median(name, True):.1f})"
        print(f"  {name:<24} {median(name):6.1f}{e2e}")
    print(f"1 worker / CLI: {ratio('1 worker, 1 range', 'CLI'):.2f} (1 range), "
          f"{ratio('1 worker, 2 ranges', 'CLI'):.2f} (2 ranges); target >= {TARGET_ONE_WORKER:.2f}")
    for name in ("2 workers, 2 ranges", "1 worker x2, 2 ranges"):
        print(f"{name} / 1 worker, 2 ranges: {ratio(name, '1 worker, 2 ranges'):.2f}; "
              f"target >= {TARGET_TWO_WORKERS:.1f}")
    print(f"the machine's own ceiling, 2 CLIs side by side / 1 CLI: "
          f"{ratio('2 CLIs side by side', 'CLI'):.2f}")


if __name__ == "__main__":
    main()

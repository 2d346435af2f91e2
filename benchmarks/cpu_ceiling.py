"""What two processes can get out of this machine at all (a script; the ceiling behind service_rate).

The service issue asks for one worker at >= 80 % of the CLI's frames/s *and* two workers at
>= 1.6x one worker. Together that is two workers at >= 1.28x the CLI. This script measures
the most that any two measuring processes reach here, so that the two targets can be judged
against the machine rather than the service:

- "CLI": the engine as ``vesselmotion process`` runs it (FFmpeg's and OpenCV's threads);
- "2 x CLI": two of those side by side (their frames/s summed);
- "1 thread": one process with FFmpeg decoding in one thread and OpenCV on one thread,
  pinned to core 0 (the decode thread and the measurement share that core);
- "2 x 1 thread": two of those, pinned to cores 0 and 1 (no sharing at all).

Rounds interleave the four so that other load on the machine touches all of them; each
figure is the median over the rounds. The clip is the 10 s 1080p crf-20 study scene of
service_rate.py (rendered into --clip when missing), all three targets, seeded.

    .venv/bin/python benchmarks/cpu_ceiling.py [--clip DIR] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _measure(clip: Path, single: bool) -> float:
    """Frames/s of measuring the clip once (in this process)."""
    import cv2

    from vesselmotion.formats.camera import read_camera
    from vesselmotion.formats.seed import read_seed
    from vesselmotion.formats.vessel import read_vessel
    from vesselmotion.ingest.pipeline import measure_source
    from vesselmotion.ingest.sources import VideoFileSource

    if single:
        cv2.setNumThreads(1)
    camera, vessel, seed = (read_camera(clip / "camera.json"), read_vessel(clip / "vessel.json"),
                            read_seed(clip / "seed.json"))
    t0 = time.perf_counter()
    with VideoFileSource(clip / "video.mp4", threads=not single) as src:
        records = measure_source(src, camera, vessel, seed)
    return len(records) / (time.perf_counter() - t0)


def _spawn(clip: Path, single: bool, core: int | None) -> subprocess.Popen:
    cmd = [sys.executable, __file__, "--child", "single" if single else "default", "--clip", str(clip)]
    if core is not None:
        cmd = ["taskset", "-c", str(core)] + cmd
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def _run(clip: Path, single: bool, cores: list[int | None]) -> float:
    """Summed frames/s of len(cores) processes started together."""
    procs = [_spawn(clip, single, c) for c in cores]
    total = 0.0
    for p in procs:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f"a measuring process failed (exit {p.returncode})")
        total += json.loads(out.strip().splitlines()[-1])["fps"]
    return total


def _ensure_clip(folder: Path) -> Path:
    if (folder / "video.mp4").exists() and (folder / "seed.json").exists():
        return folder
    from vesselmotion.synth.presets import default_scene
    from vesselmotion.synth.render import RenderOptions
    from vesselmotion.synth.writer import render_clip

    print(f"rendering the clip into {folder} ...", file=sys.stderr)
    render_clip(default_scene(), folder, duration_s=10.0, fps=25.0, options=RenderOptions(seed=1, crf=20))
    return folder


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clip", type=Path, default=Path("data/bench/cpu_ceiling/clip"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--child", choices=("single", "default"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps({"fps": _measure(args.clip, args.child == "single")}))
        return
    if os.cpu_count() is None or os.cpu_count() < 2:
        raise SystemExit("needs at least two cores")
    clip = _ensure_clip(args.clip)
    rows: dict[str, list[float]] = {"CLI": [], "2 x CLI": [], "1 thread": [], "2 x 1 thread": []}
    for k in range(args.rounds):
        rows["CLI"].append(_run(clip, False, [None]))
        rows["2 x CLI"].append(_run(clip, False, [None, None]))
        rows["1 thread"].append(_run(clip, True, [0]))
        rows["2 x 1 thread"].append(_run(clip, True, [0, 1]))
        print(f"round {k + 1}: " + ", ".join(f"{n} {v[-1]:.1f}" for n, v in rows.items()), file=sys.stderr)
    med = {n: statistics.median(v) for n, v in rows.items()}
    cli = med["CLI"]
    print(f"cpu ceiling: 10 s 1080p crf-20 clip, {args.rounds} rounds (median), {os.cpu_count()} cores")
    for n, v in med.items():
        print(f"  {n:<14} {v:7.1f} frames/s  ({v / cli:.2f} x the CLI)")
    best = max(med["2 x CLI"], med["2 x 1 thread"])
    need = 0.8 * 1.6 * cli
    print(f"  two processes at best: {best:.1f} frames/s = {best / cli:.2f} x the CLI")
    print(f"  the service targets together need two workers >= 0.8 x 1.6 = 1.28 x the CLI = {need:.1f} frames/s: "
          + ("within the machine" if best >= need else "beyond what two processes reach on this machine"))
    print(f"  single-threaded scaling: 2 x 1 thread / 1 thread = {med['2 x 1 thread'] / med['1 thread']:.2f}")


if __name__ == "__main__":
    main()

"""What tracking alone costs per frame of the 1080p benchmark clip, without decoding.

Usage::

    python benchmarks/track_cost.py [--workdir DIR] [--frames N] [--repeat R]

Renders (or re-uses, in ``--workdir``) the clip of ``vesselmotion bench accuracy`` (seed 1,
crf 20: two cubes, the meshed bridge and the hull's edges, seeded), decodes its first N
frames into memory, and tracks them R times over with the default configuration. Prints
the ms per frame of each round and the fastest, and the surge / sway / heave RMSE of the
last round against the truth.

Why beside ``bench accuracy``'s frames/s: that rate includes decoding, which runs in a
second thread on the other core and competes with the tracking for it, so on a shared
machine it moves by 10-20 % from run to run. This figure is the engine's own cost, and
the fastest of several rounds (and the CPU time, which a busy machine's stolen time does
not inflate) is steady enough to compare two versions of the code in alternating runs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from vesselmotion.analysis.accuracy import errors_against_truth
from vesselmotion.cli.bench import _render_clip
from vesselmotion.formats.camera import read_camera
from vesselmotion.formats.motions import read_motions
from vesselmotion.formats.seed import read_seed
from vesselmotion.formats.vessel import read_vessel
from vesselmotion.ingest.pipeline import measure_frames, series_from_records
from vesselmotion.ingest.sources import open_source
from vesselmotion.vision.tracker import TrackerConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, default=Path("data/bench/accuracy"),
                    help="where the clip is rendered (the same folder as bench accuracy's)")
    ap.add_argument("--frames", type=int, default=250, help="frames decoded and tracked (of 500)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds of tracking them")
    args = ap.parse_args()
    if args.frames < 2 or args.repeat < 1:
        ap.error("--frames must be >= 2 and --repeat >= 1")
    clip = _render_clip(args.workdir / "clip-1920x1080-20s-seed1-crf20", 20.0, (1920, 1080), 1, 20, quiet=False)
    camera, vessel, seed = read_camera(clip.camera), read_vessel(clip.vessel), read_seed(clip.seed)
    with open_source(clip.video) as src:
        frames = [f for _, f in zip(range(args.frames), src)]
    times, cpu, records = [], [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        records = list(measure_frames(iter(frames), camera, vessel, seed, TrackerConfig()))
        times.append((time.perf_counter() - t0) / len(frames) * 1e3)
        cpu.append((time.process_time() - c0) / len(frames) * 1e3)
    errors = errors_against_truth(series_from_records(records), read_motions(clip.truth))
    print(f"tracking alone, {len(frames)} frames of {clip.video} (1080p, default configuration):")
    print(f"  ms per frame, each round: {' '.join(f'{t:.2f}' for t in times)}; fastest {min(times):.2f} "
          f"({1000 / min(times):.0f} frames/s of tracking)")
    print(f"  CPU ms per frame (all threads; a busy machine's stolen time not counted): "
          f"{' '.join(f'{t:.2f}' for t in cpu)}; least {min(cpu):.2f}")
    rmse = errors.rmse
    print(f"  RMSE of the last round: surge {rmse['surge']:.3f}, sway {rmse['sway']:.3f}, "
          f"heave {rmse['heave']:.3f} mm ({errors.n_compared} frames; a check that the figure is of working tracking)")


if __name__ == "__main__":
    main()

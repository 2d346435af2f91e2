"""How many samples a second one berth's alarm monitor judges (all six DOFs), once its
window is full.

Usage::

    python benchmarks/alarm_rate.py [--fps 25] [--samples 2500]

Two cases, the PIANC container preset (100 % efficiency) with the default settings (10
prototype minutes of window): a full-size vessel (the window holds 600 s x fps samples)
and a 1:100 model (60 s x fps). Random motions; the window is filled before timing. A live
stream at ``fps`` costs ``fps / rate`` of a core; a recording of N frames takes N / rate s.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from vesselmotion.criteria import AlarmSettings, BerthConfig, BerthMonitor, berth_criteria
from vesselmotion.workers.alarm_store import preset_by_key


def rate(scale: float, fps: float, n_timed: int) -> tuple[float, int]:
    """(samples/s judged, samples in the window) for a vessel of scale 1:``scale``."""
    criteria = berth_criteria(preset_by_key("Container vessels / 100% efficiency"))
    settings = AlarmSettings()
    monitor = BerthMonitor(BerthConfig("bench", criteria, settings, scale, 1 / fps))
    n_fill = int(settings.window_s / math.sqrt(scale) * fps)
    motions = np.random.default_rng(0).normal(0.0, 0.01, (n_fill + n_timed, 6))
    for i in range(n_fill):
        monitor.push(i / fps, motions[i])
    started = time.perf_counter()
    for i in range(n_fill, n_fill + n_timed):
        monitor.push(i / fps, motions[i])
    return n_timed / (time.perf_counter() - started), n_fill


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--samples", type=int, default=2500, help="samples timed per case")
    args = parser.parse_args()
    for scale, label in ((1.0, "full size"), (100.0, "1:100 model")):
        judged, window = rate(scale, args.fps, args.samples)
        print(f"{label:12s} window {window:6d} samples: {judged:8.0f} samples/s "
              f"({100 * args.fps / judged:.1f} % of a core at {args.fps:g} fps)")


if __name__ == "__main__":
    main()

"""What a face seen edge-on costs the tracker: ms per frame with and without a sliver.

Usage::

    python benchmarks/sliver_cost.py [--frames N] [--repeat R]

Renders, with the static bench's set-up (``bench verification``), N still frames of the lone
80 mm cube at its reference pose and N at heave +1500 mm, where its top face is a 2.5-4 px
sliver along the side faces' top edges and those edges are measured by the two-step fit
(:func:`vesselmotion.vision.edges._two_step_offsets`). Each set is tracked R times over
(after one initialisation from an operator's seed), with the corner solve and with the
model-based edge refinement; every line prints the median ms per tracked frame of the R
rounds. A still is tracked like a video frame: the same search radius and passes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from vesselmotion.bench.verification import VerificationSetup, _operator_seeds, verification_scene
from vesselmotion.synth.render import RenderOptions
from vesselmotion.synth.writer import render_static
from vesselmotion.vision.pose import SolverConfig
from vesselmotion.vision.tracker import TrackerConfig, VesselTracker

POSES = {"reference pose (no sliver)": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
         "heave +1500 mm (top face a sliver)": (0.0, 0.0, 1.5, 0.0, 0.0, 0.0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    setup = VerificationSetup()
    scene = verification_scene(setup)
    solver = SolverConfig(method="sqpnp")
    configs = {"corner solve": TrackerConfig(solver=solver),
               "edge refinement": TrackerConfig(solver=solver, model_refine=True)}
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, pose) in enumerate(POSES.items()):
            P = np.repeat(np.array([pose]), args.frames, axis=0)
            folder = Path(tmp) / f"pose{k}"
            render_static(scene, P, folder, RenderOptions(seed=setup.seed, supersample=setup.supersample))
            images = [cv2.imread(str(folder / f"image_{k:04d}.png"), cv2.IMREAD_GRAYSCALE) for k in range(args.frames)]
            seed = _operator_seeds(scene, P[:1], setup.seed)[0]
            for label, config in configs.items():
                tracker = VesselTracker(scene.camera, scene.vessel, config)
                first = tracker.initialise(images[0], seed)
                rounds, statuses = [], set()
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    for image in images:
                        statuses.add(tracker.track(image).status)
                    rounds.append((time.perf_counter() - t0) / len(images) * 1000)
                print(f"{name:38s} {label:16s} {np.median(rounds):6.2f} ms/frame  "
                      f"(initialised {first.status}; tracked {', '.join(sorted(statuses))})")


if __name__ == "__main__":
    main()

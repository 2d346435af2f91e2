"""The demo clip: the study-like synthetic scene moving in a seamless loop, rendered once.

The clip is small (960x540, 6 s at 25 fps: about 10 s of CPU to render) and cached
under ``<data_dir>/demo/clip`` with a stamp of what was rendered, so a second ``demo
install`` reuses it. Every motion is a sum of sines whose periods are the clip's length
and half of it, so the last frame runs into the first without a jump: played in a loop
it is an endless live stream with a known truth.

The stored vessel is the clip's vessel.json with the bridge block's mesh faces written
into the document (as the vessels API stores an uploaded mesh), so that the block's edges
are measured too: at this resolution the two 80 mm cubes on the centreline alone leave
roll several times less certain than with the block.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.statistics import peak_to_peak
from ..formats.motions import read_motions
from ..formats.vessel import read_vessel, vessel_to_dict
from ..motion.series import DOFS
from ..synth.motions import SineMotion
from ..synth.presets import default_scene
from ..synth.render import RenderOptions
from ..synth.writer import render_clip
from .feed import clip_folder

__all__ = ["DemoClip", "DEMO_SIZE_WH", "DEMO_DURATION_S", "DEMO_FPS", "loop_motion",
           "demo_clip"]

DEMO_SIZE_WH = (960, 540)
DEMO_DURATION_S = 6.0
DEMO_FPS = 25.0
#: Model amplitudes of the two components (period L and L/2) per DOF: m, m, m, deg, deg, deg.
_AMPLITUDES = ((0.015, 0.005), (0.010, 0.004), (0.006, 0.002), (1.2, 0.4), (0.8, 0.3), (0.6, 0.2))
_PHASE_SEED = 7
_RENDER_SEED = 3


@dataclass(frozen=True)
class DemoClip:
    """The rendered clip's files and what the demo stores from them.

    Attributes
    ----------
    folder : Path
        ``video.mp4``, ``camera.json``, ``vessel.json``, ``seed.json``, ``truth.csv``...
    camera_json, vessel_json, seed_json : dict
        camera.json; vessel.json (mesh faces included); seed.json.
    peak_to_peak : dict
        The truth's peak-to-peak over the loop per DOF (model scale: m or deg).
    n_frames : int
    """

    folder: Path
    camera_json: dict
    vessel_json: dict
    seed_json: dict
    peak_to_peak: dict
    n_frames: int

    @property
    def video(self) -> Path:
        return self.folder / "video.mp4"


def loop_motion(duration_s: float) -> SineMotion:
    """Six motions with periods ``duration_s`` and ``duration_s / 2``: a seamless loop."""
    rng = np.random.default_rng(_PHASE_SEED)
    periods = np.array([[duration_s, duration_s / 2]] * 6)
    return SineMotion(np.array(_AMPLITUDES), periods, rng.uniform(0, 2 * np.pi, (6, 2)))


def _made() -> dict:
    return {"size_wh": list(DEMO_SIZE_WH), "duration_s": DEMO_DURATION_S, "fps": DEMO_FPS,
            "amplitudes": [list(a) for a in _AMPLITUDES], "seed": _RENDER_SEED, "version": 2}


def demo_clip(data_dir: Path, progress=None) -> DemoClip:  # noqa: ANN001 - callable(done, total)
    """The demo clip of ``data_dir``, rendered now unless a complete one is cached."""
    folder = clip_folder(data_dir)
    stamp = folder / "demo.json"
    if not (stamp.exists() and json.loads(stamp.read_text()).get("made") == _made()):
        if folder.exists():
            shutil.rmtree(folder)
        render_clip(default_scene(DEMO_SIZE_WH), folder, duration_s=DEMO_DURATION_S, fps=DEMO_FPS,
                    motion=loop_motion(DEMO_DURATION_S), options=RenderOptions(seed=_RENDER_SEED), progress=progress)
        stamp.write_text(json.dumps({"made": _made()}))  # written last: the cache is complete
    return _read(folder)


def _read(folder: Path) -> DemoClip:
    camera = json.loads((folder / "camera.json").read_text())
    vessel = vessel_to_dict(read_vessel(folder / "vessel.json"))  # faces from the mesh file
    seed = json.loads((folder / "seed.json").read_text())
    truth = read_motions(folder / "truth.csv")
    spans = {dof: float(peak_to_peak(truth.motions[:, i])) for i, dof in enumerate(DOFS)}
    return DemoClip(folder, camera, vessel, seed, spans, len(truth.t_s))

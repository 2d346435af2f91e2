"""Session-wide synthetic clips for the engine's end-to-end tests (rendered once per run).

Registered as a pytest plugin by tests/conftest.py. The clips come from the product's
renderer, whose own tests check it against analytic coverage; the engine's tests then judge
the engine against the renderer's ground truth (truth.csv, truth_points.npz), never against
the engine's own earlier output.
"""

from __future__ import annotations

import pytest

from vesselmotion.bench.accuracy import ClipFiles


@pytest.fixture(scope="session")
def small_clip(tmp_path_factory) -> ClipFiles:
    """The study-like scene at 960x540, 2 s at 25 fps (50 frames), H.264."""
    from vesselmotion.synth.presets import default_scene
    from vesselmotion.synth.render import RenderOptions
    from vesselmotion.synth.writer import render_clip

    folder = tmp_path_factory.mktemp("small_clip")
    render_clip(default_scene((960, 540)), folder, duration_s=2.0, fps=25.0, options=RenderOptions(seed=3))
    return ClipFiles(folder)


@pytest.fixture(scope="session")
def marker_clip(tmp_path_factory) -> ClipFiles:
    """The model with three ArUco markers (synth marker_scene) at 1280x720, 2 s at 25 fps, H.264."""
    from vesselmotion.synth.presets import marker_scene
    from vesselmotion.synth.render import RenderOptions
    from vesselmotion.synth.writer import render_clip

    folder = tmp_path_factory.mktemp("marker_clip")
    render_clip(marker_scene((1280, 720)), folder, duration_s=2.0, fps=25.0, options=RenderOptions(seed=5))
    return ClipFiles(folder)


#: The shifted clip: the study-like scene at 960x540, 7 s at 25 fps, in which cube_aft is
#: knocked 5 mm along the vessel (x) out of place at 4 s (vessel.json keeps it where it was).
SHIFTED_CLIP_SHIFT_AT_S = 4.0
SHIFTED_CLIP_FPS = 25.0


@pytest.fixture(scope="session")
def shifted_clip(tmp_path_factory) -> ClipFiles:
    """See SHIFTED_CLIP_SHIFT_AT_S."""
    from vesselmotion.synth.presets import default_scene
    from vesselmotion.synth.render import RenderOptions
    from vesselmotion.synth.scene import TargetShift
    from vesselmotion.synth.writer import render_clip

    folder = tmp_path_factory.mktemp("shifted_clip")
    render_clip(default_scene((960, 540)), folder, duration_s=7.0, fps=SHIFTED_CLIP_FPS, options=RenderOptions(seed=3),
                shift=TargetShift("cube_aft", SHIFTED_CLIP_SHIFT_AT_S, (0.005, 0.0, 0.0)))
    return ClipFiles(folder)

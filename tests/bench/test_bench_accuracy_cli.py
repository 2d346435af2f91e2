"""`vesselmotion bench accuracy` end to end on a tiny clip: every row is there and measured."""

import re

import pytest
from click.testing import CliRunner

from vesselmotion.cli import main

ROWS = ("sqpnp+lm+weighted, all targets", "posit (the study's), all", "default, unseeded (detector)",
        "default, the two cubes only", "default, superstructure only", "default, on-deck targets only (no hull)",
        "on-deck targets + model-based edge refinement",
        "default + RTS smoother (6.5 Hz)",
        "low-contrast clip (contrast 0.5)", "640x360 clip", "markers clip: 3 ArUco, unaided",
        "markers clip: 3 ArUco, seeded", "lab recording crf 16 (", "lab recording crf 16, on-deck targets only",
        "lab recording crf 16, unseeded",
        "cube_aft moved 2/0/0 mm at 0.2 s, target health", "cube_aft moved 2/0/0 mm at 0.2 s, no health",
        "cube_fwd moved 0/0/5 mm at 0.2 s, target health", "cube_fwd moved 0/0/5 mm at 0.2 s, no health")


@pytest.mark.slow
def test_the_table_has_every_condition_with_numbers(tmp_path):
    result = CliRunner().invoke(main, ["bench", "accuracy", "--duration", "0.4", "--resolution", "960x540",
                                       "--workdir", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    for row in ROWS:
        line = next((ln for ln in lines if ln.startswith(row)), None)
        assert line is not None, f"row {row!r} missing"
        values = [float(v) for v in re.findall(r"-?\d+\.\d+", line[len(row):].split(")")[-1])]
        # 6 RMSEs, max mm, max deg, fps; a 10-frame clip at half HD is still within a few mm.
        assert len(values) == 9 and all(0 <= v < 20 for v in values[:6]), line
        assert re.search(r"\b10/10\b", line), line
    # The clips are kept for the next run (re-used when their parameters match).
    assert len(list(tmp_path.glob("*/video.mp4"))) == 7

"""The formats and motion layers must not pull in web, database or queue code."""

import subprocess
import sys

CODE = """
import sys
import vesselmotion.formats.camera, vesselmotion.formats.vessel, vesselmotion.formats.seed
import vesselmotion.formats.motions, vesselmotion.motion.poses, vesselmotion.motion.froude
bad = [m for m in ("fastapi", "sqlalchemy", "celery", "redis", "starlette", "pydantic") if m in sys.modules]
print(",".join(bad))
"""


def test_no_web_db_or_queue_imports():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""

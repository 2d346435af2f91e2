"""The pure layers never load web, database or queue code (checked in a fresh interpreter)."""

from __future__ import annotations

import json
import subprocess
import sys

PURE_PACKAGES = ["vesselmotion.vision", "vesselmotion.motion", "vesselmotion.analysis",
                 "vesselmotion.criteria", "vesselmotion.formats", "vesselmotion.synth",
                 "vesselmotion.ingest"]
PURE_MODULES = ["vesselmotion.targets", "vesselmotion.errors"]
FORBIDDEN_TOP = ["fastapi", "starlette", "uvicorn", "sqlalchemy", "alembic", "psycopg",
                 "celery", "kombu", "redis"]
FORBIDDEN_OWN = ["vesselmotion.db", "vesselmotion.api", "vesselmotion.workers",
                 "vesselmotion.settings"]

# Imports every pure module one after the other and notes which one first pulled in a
# forbidden module, so that a failure names the culprit.
PROBE = r"""
import importlib, json, pkgutil, sys
packages, modules, top, own = json.loads(sys.argv[1])

def forbidden():
    return {m for m in sys.modules
            if m.split(".")[0] in top or any(m == o or m.startswith(o + ".") for o in own)}

names = list(modules)
for package in packages:
    names.append(package)
    root = importlib.import_module(package)
    names += [i.name for i in pkgutil.walk_packages(root.__path__, package + ".")]
seen, culprits, errors = forbidden(), {}, {}
for name in names:
    try:
        importlib.import_module(name)
    except Exception as err:
        errors[name] = f"{type(err).__name__}: {err}"
    new = forbidden() - seen
    if new:
        culprits[name] = sorted(new)
        seen |= new
print(json.dumps({"imported": names, "culprits": culprits, "errors": errors}))
"""


def _probe() -> dict:
    args = json.dumps([PURE_PACKAGES, PURE_MODULES, FORBIDDEN_TOP, FORBIDDEN_OWN])
    done = subprocess.run([sys.executable, "-c", PROBE, args], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_pure_layers_load_no_web_database_or_queue_code() -> None:
    report = _probe()
    assert report["errors"] == {}, "pure modules that fail to import"
    assert report["culprits"] == {}, "pure modules that load web/DB/queue code"
    for package in PURE_PACKAGES:
        assert package in report["imported"]
    # Not vacuous: the shared contracts and real submodules were imported.
    assert "vesselmotion.motion.rotations" in report["imported"]
    assert "vesselmotion.vision.camera" in report["imported"]


def test_the_probe_would_catch_a_violation() -> None:
    args = json.dumps([[], ["vesselmotion.db.base"], FORBIDDEN_TOP, FORBIDDEN_OWN])
    done = subprocess.run([sys.executable, "-c", PROBE, args], capture_output=True, text=True,
                          timeout=120)
    culprits = json.loads(done.stdout.strip().splitlines()[-1])["culprits"]
    assert "sqlalchemy" in culprits["vesselmotion.db.base"]

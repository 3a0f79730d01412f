"""The dependency boundary: importing the tracker library loads no web stack, no service and
no evaluation-only dependency (the library is numpy + OpenCV; the service's image installs
only those besides the web stack)."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import tracker

FORBIDDEN = (
    "fastapi",
    "starlette",
    "pydantic",
    "uvicorn",
    "service",
    "scipy",
    "matplotlib",
    "motmetrics",
    "trackeval",
)

_PROBE = """
import importlib, json, sys
forbidden = set(json.loads(sys.argv[1]))
for name in sys.argv[2:]:
    importlib.import_module(name)
print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & forbidden)))
"""


def _loaded_forbidden(modules: list[str]) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(FORBIDDEN), *modules],
        capture_output=True,
        text=True,
        check=True,
    )
    result: list[str] = json.loads(out.stdout)
    return result


def tracker_modules() -> list[str]:
    names = ["tracker"]
    for info in pkgutil.walk_packages(tracker.__path__, "tracker."):
        if info.name == "tracker.eval" or info.name.startswith("tracker.eval."):
            continue
        names.append(info.name)
    return names


def test_tracker_modules_are_found() -> None:
    names = tracker_modules()
    assert "tracker.pipeline" in names and "tracker.synth" in names
    assert not any(n.startswith("tracker.eval") for n in names)


def test_tracker_imports_no_web_stack() -> None:
    assert _loaded_forbidden(tracker_modules()) == []


def test_probe_detects_a_violation() -> None:
    # The same probe must notice a forbidden import, or the test above could never fail.
    assert _loaded_forbidden(["tracker", "pydantic"]) == ["pydantic"]


def test_a_tracker_step_imports_no_eval_dependency() -> None:
    # Some imports happen only when code runs: step a tracker over a synthetic scene.
    probe = (
        "import json, sys\n"
        "from tracker import Tracker\n"
        "from tracker.synth import demo_scene\n"
        "t = Tracker()\n"
        "for f in demo_scene(frames=30): t.step(f)\n"
        "loaded = {m.split('.')[0] for m in sys.modules}\n"
        "print(json.dumps(sorted(loaded & set(json.loads(sys.argv[1])))))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe, json.dumps(FORBIDDEN)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(out.stdout) == []


def test_the_service_uses_only_the_trackers_public_api() -> None:
    """``service`` imports names from ``tracker`` itself (its ``__all__``), never from its
    modules: what the service relies on is what the library promises."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "service"
    found = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if node.module.startswith("tracker."):
                    found.append(f"{path.name}: from {node.module}")
                elif node.module == "tracker":
                    found += [
                        f"{path.name}: {a.name}"
                        for a in node.names
                        if a.name not in tracker.__all__
                    ]
            elif isinstance(node, ast.Import):
                found += [
                    f"{path.name}: import {a.name}" for a in node.names if "tracker." in a.name
                ]
    assert found == []

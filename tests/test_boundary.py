"""The dependency boundary: importing the tracker library loads no web stack, no service and
no evaluation-only dependency (the library is numpy + OpenCV; the service's image installs
only those besides the web stack)."""

from __future__ import annotations

import ast
import json
import pkgutil
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import tracker

REPO = Path(__file__).resolve().parents[1]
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
    return ["tracker"] + [i.name for i in pkgutil.walk_packages(tracker.__path__, "tracker.")]


def test_tracker_modules_are_found() -> None:
    names = tracker_modules()
    assert "tracker.pipeline" in names and "tracker.synth" in names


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


def _absolute(node: ast.ImportFrom, package: str) -> str:
    """The module an ``import from`` names, relative imports resolved within ``package``."""
    if not node.level:
        return node.module or ""
    parts = package.split(".")
    return ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))


def _private_uses(root: Path, package: str) -> list[str]:
    """Imports of the library's private parts by the files under ``root`` (the package
    ``package``): a module ``tracker.X`` or a name from ``tracker`` that is not in
    ``tracker.__all__``. The package's own modules are not the library's."""
    public = set(tracker.__all__)
    found = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names: list[tuple[str, list[str]]] = []
            if isinstance(node, ast.ImportFrom):
                names = [(_absolute(node, package), [a.name for a in node.names])]
            elif isinstance(node, ast.Import):
                names = [(a.name, []) for a in node.names]
            for module, imported in names:
                parts = module.split(".")
                if parts[0] != "tracker" or module.startswith(package):
                    continue
                if len(parts) > 1 and parts[1] not in public:
                    found.append(f"{path.name}: from {module}")
                elif len(parts) == 1:
                    found += [f"{path.name}: {n}" for n in imported if n not in public]
    return found


@pytest.mark.parametrize(
    ("folder", "package"),
    [("service", "service"), ("evaluation/flowsentry_eval", "flowsentry_eval")],
)
def test_only_the_public_api_is_used_from_outside_the_library(folder: str, package: str) -> None:
    """The service and the evaluation with its baselines use what the library promises
    (``tracker.__all__``, whose ``boxes`` is a public module), never its internals."""
    assert _private_uses(REPO / folder, package) == []


def test_the_check_catches_a_private_import(tmp_path: Path) -> None:
    lines = ["from tracker.objects import ObjectTracker", "from ..window import x"]
    lines += ["from tracker import Tracker, boxes", "from .metrics import evaluate"]
    (tmp_path / "m.py").write_text("\n".join(lines) + "\n")
    # As if in a package inside the library (relative imports reach its modules).
    assert _private_uses(tmp_path, "tracker.extra") == [
        "m.py: from tracker.objects",
        "m.py: from tracker.window",
    ]


def test_the_wheel_holds_the_library_and_the_service_not_the_harness(tmp_path: Path) -> None:
    # Built from a copy of what the package is made of (no build folder of earlier builds).
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    for name in ("tracker", "service", "evaluation"):
        shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation"]
        + [str(src), "-w", str(tmp_path / "wheel")],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = (tmp_path / "wheel").glob("flowsentry-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {"tracker/pipeline.py", "tracker/py.typed", "service/app.py"} <= set(names)
    assert not [n for n in names if n.startswith("flowsentry_eval")]
    assert all(n.startswith(("tracker/", "service/", "flowsentry-")) for n in names), names

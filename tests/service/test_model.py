"""The service's shared vocabulary is defined once (service/model.py) and agrees with what
is built on it: the REST counters, the states of the API and of the metrics, the worker's
counters; and the store reads a row without the tracker or OpenCV."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from service.model import (
    COUNTERS,
    CUMULATIVE,
    State,
    StreamSpec,
    WorkerTiming,
    running_mean,
    zero_counters,
)
from service.schemas import Counters, StreamOut
from service.urls import check_url
from service.worker import Worker
from tracker import TrackerConfig


def test_rest_counters_are_the_workers_plus_what_the_api_adds(tmp_path: Path) -> None:
    spec = StreamSpec(id="x", name="x", url="synthetic://demo")
    parsed = check_url(spec.url, tmp_path, [])
    w = Worker(spec, parsed, TrackerConfig(), WorkerTiming(), publish=lambda m: None)
    assert set(w.counters()) == set(zero_counters()) == set(COUNTERS) >= set(CUMULATIVE)
    assert set(Counters.model_fields) == set(zero_counters()) | {"latency_ms", "subscribers"}


def test_states_are_one_list() -> None:
    schema = StreamOut.model_json_schema()
    assert schema["$defs"]["State"]["enum"] == [s.value for s in State]


def test_running_mean() -> None:
    assert running_mean(0.0, 5.0, first=True) == 5.0
    assert running_mean(10.0, 20.0, first=False) == 11.0


def test_the_store_needs_neither_the_tracker_nor_opencv() -> None:
    code = (
        "import sys, service.store; print(sorted({'cv2', 'tracker', 'numpy'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_per_stream_metric_reads_a_counter() -> None:
    from service.metrics import _PER_STREAM

    keys = {key for _, _, key, _ in _PER_STREAM}
    assert keys <= set(zero_counters()) | {"subscribers"}

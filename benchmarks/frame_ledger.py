"""Where a served frame's time goes: ms per frame of every stage from the decoder to the
text a WebSocket subscriber is sent, for one stream and for several at once (issue #26).

    .venv/bin/python benchmarks/frame_ledger.py [--size 384x288] [--frames 300]
        [--streams 1,8] [--points] [--against REV [--rounds 2]]

Each stream is the service's own ``Worker`` (service/worker.py: its reader and tracker
threads) on PETS09 transcoded to H.264 (benchmarks/clips.py), not paced (``realtime:
false``: as fast as it goes, no frame lost), with one zone and one counting line, and
publishing as a worker process does: each message goes over a real ``multiprocessing``
pipe as the pool's ``Published`` report (pickled, written; read, unpickled on the other
end, service/pool.py), and there a ``Hub`` (service/hub.py) with one subscriber
(``--points``: one that asked for the points) turns it into the JSON text the API would
send. Not covered: the event loop's hand-over (``call_soon_threadsafe``) and the WebSocket
write itself (``benchmarks/service_streams.py`` measures the whole service end to end).

Each stage is timed by wrapping the function that implements it, in CPU time of the thread
that runs it (``time.thread_time``: the reader and the tracker threads share the GIL, and
wall time would count one's waits in the other's stages); per frame tracked (decoding and
reformatting: per frame read). "frame message" is what the worker's ``_emit`` spends beside
the zones, the events and the hand-over (the message's dictionary). "receiving end" is
the CPU time of the thread that reads the pipe and feeds the hub, per frame: the API
process's share without the event loop and the socket. The last rows: the worker's stages
summed, and its process's CPU time per frame without the receiving thread (decoding and
swscale run threads of their own, which the per-thread rows do not see). With
``--streams N`` the N streams run in N processes at once (as the pool spreads streams over
its worker processes), each timed as above; a row is the mean over the streams. PETS09 is read from
$FLOWSENTRY_DATA.

``--against REV``: the same ledger of commit REV beside this tree's, in the same run (the
machine drifts): REV's tree is exported (``git archive``) and its own copy of this script
run there with the same arguments, and this tree's; ``--rounds N`` runs the pair N times,
REV first in odd rounds and second in even ones (the second of a pair measures a few per
cent slower whatever the code), and ends with a summary: each stage's mean over the rounds
in both trees, and the geometric mean and range of this tree's figure over REV's, round by
round (the table ``docs/service.md`` shows). REV must have this script (it came with
commit 5660ba4); for an older tree, ``benchmarks/service_streams.py`` measures the whole
service instead.
"""

from __future__ import annotations

import argparse
import collections
import math
import multiprocessing as mp
import os
import subprocess
import sys
import tempfile
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval.paths import ENV_VAR, data_dir  # noqa: E402

from benchmarks.clips import parse_size, pets_h264  # noqa: E402
from service.av_source import AvSource  # noqa: E402
from service.events import Events  # noqa: E402
from service.hub import Hub, Subscriber  # noqa: E402
from service.messages import WorkerMessage  # noqa: E402
from service.model import StreamSpec, WorkerTiming  # noqa: E402
from service.pool import Published  # noqa: E402
from service.urls import check_url  # noqa: E402
from service.worker import Worker  # noqa: E402
from service.zones import Analytics  # noqa: E402
from tracker import Tracker, TrackerConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DECODE, REFORMAT = "decode (PyAV, software)", "reformat (gray, processing size)"
TRACK, ZONES, EVENTS = "tracker step", "zones and lines", "events"
EMIT, SEND = "frame message", "hand-over: pickle + pipe write"
RECV, HUB = "hand-over: pipe read + unpickle", "hub: JSON for one subscriber"
RECEIVER = "receiving end, CPU per frame"
PROCESS = "worker's process CPU per frame, all its threads (FFmpeg's and swscale's too)"
ROWS = (DECODE, REFORMAT, TRACK, ZONES, EVENTS, EMIT, SEND, RECV, HUB)
ZONE = {"name": "left half", "points": [[0.0, 0.0], [0.5, 0.0], [0.5, 1.0], [0.0, 1.0]]}
LINE = {"name": "middle", "a": [0.5, 0.0], "b": [0.5, 1.0]}


class Ledger:
    """Seconds and calls per stage label."""

    def __init__(self) -> None:
        self.seconds: collections.defaultdict[str, float] = collections.defaultdict(float)
        self.calls: collections.Counter[str] = collections.Counter()

    def wrap(self, owner: Any, name: str, label: str) -> None:
        """Time every call of ``owner.name`` under ``label``."""
        fn = getattr(owner, name)

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[label] += time.thread_time() - t0
                self.calls[label] += 1

        setattr(owner, name, timed)


def one_stream(video: str, frames: int, points: bool) -> dict[str, float]:
    """One stream's ledger: ms per frame per stage, its frames and wall seconds."""
    cv2.setNumThreads(1)  # as each worker process's tracker runs
    ledger = Ledger()
    ledger.wrap(AvSource, "_read_picture", DECODE)
    ledger.wrap(AvSource, "_frame", REFORMAT)
    ledger.wrap(Tracker, "step", TRACK)
    ledger.wrap(Analytics, "update", ZONES)
    ledger.wrap(Events, "step", EVENTS)
    ledger.wrap(Worker, "_emit", EMIT)  # its total; the parts above are taken out below
    ledger.wrap(Hub, "publish", HUB)
    recv_end, send_end = mp.Pipe(duplex=False)
    hub = Hub()
    sub = Subscriber(maxlen=10_000, points=points)
    hub.subscribe("ledger", sub)
    cpu = [0.0]
    done = threading.Event()

    def receive(conn: Connection) -> None:
        t0 = time.thread_time()
        while True:
            report = conn.recv()
            if report is None:
                break
            hub.publish(report.stream_id, report.message)
            sub.queue.clear()  # the socket's part is not measured here
        cpu[0] = time.thread_time() - t0
        done.set()

    def publish(msg: WorkerMessage) -> None:
        t0 = time.thread_time()
        send_end.send(Published("ledger", msg))
        ledger.seconds[SEND] += time.thread_time() - t0

    media = Path(video).parent
    spec = StreamSpec(
        id="ledger", name="ledger", url=Path(video).as_uri(), realtime=False, zones=[ZONE],
        lines=[LINE],
    )  # fmt: skip
    worker = Worker(
        spec, check_url(spec.url, media, []), TrackerConfig(), WorkerTiming(), publish=publish,
        wants_points=lambda: points,
    )  # fmt: skip
    rx = threading.Thread(target=receive, args=(recv_end,), daemon=True)
    rx.start()
    t0, cpu0 = time.perf_counter(), time.process_time()
    worker.start()
    while worker.frames_processed < frames and worker.state.value not in ("stopped", "failed"):
        time.sleep(0.01)
    wall = time.perf_counter() - t0
    worker.request_stop()
    worker.join(10.0)
    n = max(worker.frames_processed, 1)
    send_end.send(None)
    done.wait(10.0)
    process_cpu = time.process_time() - cpu0  # every frame's, the receiving thread's too
    out = {label: 1000.0 * ledger.seconds[label] / n for label in ROWS}
    out[DECODE] = 1000.0 * ledger.seconds[DECODE] / max(ledger.calls[DECODE], 1)
    out[REFORMAT] = 1000.0 * ledger.seconds[REFORMAT] / max(ledger.calls[REFORMAT], 1)
    out[EMIT] -= out[ZONES] + out[EVENTS] + out[SEND]
    # The receiving thread's CPU time, less what the hub took on it: reading the pipe and
    # unpickling.
    out[RECEIVER] = 1000.0 * cpu[0] / n
    out[RECV] = max(out[RECEIVER] - out[HUB], 0.0)
    out[PROCESS] = 1000.0 * (process_cpu - cpu[0]) / n
    out["frames"], out["fps"] = float(n), frames / wall
    return out


def _run(args: tuple[str, int, bool]) -> dict[str, float]:
    return one_stream(*args)


def ledgers(video: Path, frames: int, streams: int, points: bool) -> list[dict[str, float]]:
    """``streams`` streams at once, one process each (fresh processes: the wrappers stay in
    them)."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(streams) as pool:
        return pool.map(_run, [(str(video), frames, points)] * streams)


def table(results: dict[int, list[dict[str, float]]]) -> list[str]:
    counts = sorted(results)
    head = " | ".join(f"{n} stream{'s' if n > 1 else ''}" for n in counts)
    lines = [f"| stage (ms per frame) | {head} |", "|---" * (len(counts) + 1) + "|"]

    def mean(n: int, key: str) -> float:
        return sum(r[key] for r in results[n]) / len(results[n])

    for key in (*ROWS, RECEIVER):
        lines.append(f"| {key} | " + " | ".join(f"{mean(n, key):.3f}" for n in counts) + " |")
    worker = (DECODE, REFORMAT, TRACK, ZONES, EVENTS, EMIT, SEND)
    lines.append(
        "| worker total (the rows from decode to the pipe write) | "
        + " | ".join(f"{sum(mean(n, k) for k in worker):.3f}" for n in counts)
        + " |"
    )
    lines.append(f"| {PROCESS} | " + " | ".join(f"{mean(n, PROCESS):.3f}" for n in counts) + " |")
    lines.append(
        "| frames per second per stream (not paced) | "
        + " | ".join(f"{mean(n, 'fps'):.1f}" for n in counts)
        + " |"
    )
    return lines


def export(rev: str, into: Path) -> Path:
    """Commit ``rev``'s tree written under ``into`` (``git archive``); its copy of this script."""
    tree = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True)
    if tree.returncode:
        raise SystemExit(f"error: --against {rev}: {tree.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(into)], input=tree.stdout, check=True)
    script = into / "benchmarks" / "frame_ledger.py"
    if not script.exists():
        raise SystemExit(
            f"error: --against {rev}: that tree has no benchmarks/frame_ledger.py (it came "
            "with commit 5660ba4); benchmarks/service_streams.py measures older trees"
        )
    return script


def run_ledger(script: Path, argv: list[str], what: str) -> str:
    """What ``script`` (this file, or another tree's copy) prints with ``argv``, run in its
    own tree on this tree's data folder."""
    env = {**os.environ, ENV_VAR: str(data_dir())}
    run = subprocess.run(
        [sys.executable, str(script), *argv],
        cwd=script.parents[1], env=env, capture_output=True, text=True,
    )  # fmt: skip
    if run.returncode:
        raise SystemExit(f"error: the ledger of {what} failed:\n{run.stderr[-2000:]}")
    return run.stdout


Figures = dict[str, list[float]]
"""A printed ledger's rows: each stage's figures, one per column (stream count)."""


def parse_ledger(text: str) -> tuple[list[str], Figures]:
    """The column names (``1 stream``, ``8 streams``...) and rows of a printed ledger."""
    columns: list[str] = []
    rows: Figures = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("| ") or len(cells) < 2:
            continue
        if cells[0].startswith("stage"):
            columns = cells[1:]
            continue
        try:
            rows[cells[0]] = [float(c) for c in cells[1:]]
        except ValueError:
            continue  # the separator row
    return columns, rows


def summary(rev: str, columns: list[str], old: list[Figures], new: list[Figures]) -> str:
    """Both trees' rounds side by side: each stage's mean, and the geometric mean and
    range over rounds of this tree's figure over ``rev``'s (rows both trees print)."""
    lines = [
        f"| stage (mean of {len(old)} rounds) | {rev} | this tree | "
        f"this / {rev}, geometric mean (range over rounds) |",
        "|---|---|---|---|",
    ]
    for stage in old[0]:
        if stage not in new[0]:
            continue
        for c, column in enumerate(columns):
            a = [r[stage][c] for r in old]
            b = [r[stage][c] for r in new]
            ratios = [y / x for x, y in zip(a, b, strict=True) if x > 0]
            if not ratios:
                continue
            g = math.exp(sum(math.log(q) for q in ratios) / len(ratios)) if all(ratios) else 0.0
            label = stage if len(columns) == 1 else f"{stage}, {column}"
            lines.append(
                f"| {label} | {sum(a) / len(a):.3f} | {sum(b) / len(b):.3f} | "
                f"{g:.2f} ({min(ratios):.2f}-{max(ratios):.2f}) |"
            )
    return "\n".join(lines)


def compare(rev: str, rounds: int, argv: list[str]) -> None:
    """The ledgers of ``rev`` and of this tree, ``rounds`` pairs, in ABBA order, then
    their summary (:func:`summary`)."""
    here = subprocess.run(
        ["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True
    ).stdout.strip()
    this = f"this tree, {here}"
    parsed: dict[str, list[Figures]] = {rev: [], this: []}
    columns: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        trees = {rev: export(rev, Path(tmp)), this: Path(__file__).resolve()}
        for k in range(rounds):
            # REV first in odd rounds, this tree first in even ones: the second run of a
            # pair measured a few per cent slower, whatever the code (decoding too).
            order = list(trees) if k % 2 == 0 else list(trees)[::-1]
            print(f"round {k + 1}: {order[0]}, then {order[1]} ...", file=sys.stderr)
            for name in order:
                text = run_ledger(trees[name], argv, name)
                print(f"## {name} (round {k + 1})\n\n{text}")
                sys.stdout.flush()
                columns, rows = parse_ledger(text)
                parsed[name].append(rows)
    print(f"## Summary: {this} against {rev}\n\n{summary(rev, columns, parsed[rev], parsed[this])}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=parse_size, default=(384, 288), help="WxH of the H.264 clip")
    ap.add_argument("--frames", type=int, default=300, help="frames tracked per stream")
    ap.add_argument("--streams", default="1,8", help="stream counts, comma-separated")
    ap.add_argument("--points", action="store_true", help="the subscriber asks for the points")
    ap.add_argument("--against", metavar="REV", help="the same ledger of commit REV beside it")
    ap.add_argument("--rounds", type=int, default=2, help="with --against: pairs run (ABBA)")
    args = ap.parse_args()
    try:
        counts = sorted({int(v) for v in args.streams.split(",")})
    except ValueError:
        ap.error(f"--streams: comma-separated integers, got {args.streams!r}")
    if args.frames < 10 or not counts or min(counts) < 1:
        ap.error("--frames must be >= 10 and every stream count >= 1")
    if args.against:
        if args.rounds < 1:
            ap.error("--rounds must be >= 1")
        w, h = args.size
        argv = ["--size", f"{w}x{h}", "--frames", str(args.frames), "--streams", args.streams]
        compare(args.against, args.rounds, argv + ["--points"] * args.points)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        video = pets_h264(Path(tmp), args.size, frames=max(args.frames + 50, 100))
        print(f"PETS09 as H.264 at {args.size[0]}x{args.size[1]}, {args.frames} frames per stream")
        results: dict[int, list[dict[str, float]]] = {}
        for n in counts:
            t0 = time.perf_counter()
            results[n] = ledgers(video, args.frames, n, args.points)
            print(f"  {n} stream(s): {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print("\n".join(table(results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

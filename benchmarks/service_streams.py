"""How many camera streams does the service track in real time, and at what cost?

Starts ``python -m service`` as a separate process, adds N looping file streams of PETS09
(transcoded once to H.264 at ``--size``, 25 fps, a keyframe every 2 s, like a camera's
stream: ``benchmarks/clips.py``), subscribes one WebSocket client per stream, and after a
warm-up measures for ``--seconds``:

- fps out per stream and the fraction of frames dropped (real time = fps out >= 95% of 25
  and drops < 1%),
- capture -> publish latency (the service's ``latency_ms``) and capture -> client receipt,
  p50 / p99 over all messages,
- CPU (% of one core) and RSS of the service (its API process and worker processes), per
  stream (RSS: above the idle service).

``--capture pyav,opencv`` runs the whole ladder once per decoding path
(``FLOWSENTRY_CAPTURE``), one service after the other, in the same invocation: old path
beside new.

Usage: python benchmarks/service_streams.py [--streams 1,2,4,8,12] [--seconds 10]
       [--size 384x288] [--capture pyav] [--worker-processes N] [--set NAME=VALUE ...]
The data folder comes from FLOWSENTRY_DATA (default ../shared/data). Prints a markdown table.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import websockets

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.clips import FPS, parse_size, pets_h264  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def proc_stats(pid: int) -> tuple[float, int]:
    """(cpu seconds user+system, RSS bytes) of ``pid`` and its children (the worker
    processes), summed."""
    ticks = os.sysconf("SC_CLK_TCK")
    page = os.sysconf("SC_PAGE_SIZE")
    cpu, rss = 0.0, 0
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(d.name) == pid or int(fields[1]) == pid:
            cpu += (int(fields[11]) + int(fields[12])) / ticks
            rss += int(fields[21]) * page
    return cpu, rss


async def subscribe(url: str, stop_at: float, measure_from: float, sink: dict[str, Any]) -> None:
    async with websockets.connect(url, max_size=2**22, compression=None) as ws:
        while True:
            left = stop_at - time.time()
            if left <= 0:
                return
            try:
                text = await asyncio.wait_for(ws.recv(), left)
            except TimeoutError:
                return
            now = time.time()
            m = json.loads(text)
            if now < measure_from:
                continue
            if m["type"] == "frame":
                sink["frames"] += 1
                sink["pub"].append(m["latency_ms"])
                sink["recv"].append((now - m["ts"]) * 1000.0)
            elif m["type"] == "lag":
                sink["lag"] += m["dropped"]


def run_level(
    base: str, pid: int, n: int, seconds: float, warmup: float, clip: str
) -> dict[str, Any]:
    http = httpx.Client(base_url=base, timeout=30)
    ids = [
        http.post("/v1/streams", json={"url": f"file:{clip}", "loop": True}).json()["id"]
        for _ in range(n)
    ]
    t0 = time.time()
    measure_from = t0 + warmup
    stop_at = measure_from + seconds
    sinks = [{"frames": 0, "pub": [], "recv": [], "lag": 0} for _ in ids]

    async def main() -> None:
        ws_base = base.replace("http://", "ws://")
        tasks = [
            subscribe(f"{ws_base}/v1/streams/{sid}/ws", stop_at, measure_from, sink)
            for sid, sink in zip(ids, sinks, strict=True)
        ]

        async def snapshot_at_start() -> None:
            await asyncio.sleep(max(0.0, measure_from - time.time()))
            before.update(counters())
            before["_cpu"], before["_rss"] = proc_stats(pid)
            before["_t"] = time.time()

        await asyncio.gather(*tasks, snapshot_at_start())

    def counters() -> dict[str, dict[str, Any]]:
        return {s["id"]: s["counters"] for s in http.get("/v1/streams").json()["streams"]}

    before: dict[str, Any] = {}
    asyncio.run(main())
    after = counters()
    cpu1, rss1 = proc_stats(pid)
    elapsed = time.time() - before["_t"]
    fps_out, dropped = [], []
    for sid in ids:
        a, b = after[sid], before[sid]
        processed = a["frames_processed"] - b["frames_processed"]
        fps_out.append(processed / elapsed)
        read = a["frames_in"] - b["frames_in"]
        dropped.append((a["frames_dropped"] - b["frames_dropped"]) / max(read, 1))
    pub = np.concatenate([s["pub"] for s in sinks]) if any(s["pub"] for s in sinks) else np.zeros(1)
    recv = (
        np.concatenate([s["recv"] for s in sinks]) if any(s["recv"] for s in sinks) else np.zeros(1)
    )
    for sid in ids:
        http.delete(f"/v1/streams/{sid}")
    http.close()
    realtime = sum(f >= 0.95 * FPS and d < 0.01 for f, d in zip(fps_out, dropped, strict=True))
    return {
        "streams": n,
        "realtime_streams": realtime,
        "fps_out_min": min(fps_out),
        "fps_out_mean": float(np.mean(fps_out)),
        "dropped_pct_max": 100 * max(dropped),
        "publish_p50_ms": float(np.percentile(pub, 50)),
        "publish_p99_ms": float(np.percentile(pub, 99)),
        "client_p50_ms": float(np.percentile(recv, 50)),
        "client_p99_ms": float(np.percentile(recv, 99)),
        "cpu_pct_per_stream": 100 * (cpu1 - before["_cpu"]) / elapsed / n,
        "rss_mb": rss1 / 2**20,
        "ws_lag_dropped": sum(s["lag"] for s in sinks),
    }


def run_service(
    tmp: Path, clip: Path, capture: str, levels: list[int], args: argparse.Namespace
) -> tuple[float, list[dict[str, Any]]]:
    """One service with ``FLOWSENTRY_CAPTURE=capture``: its idle RSS (MB) and a row per
    level."""
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("FLOWSENTRY_")}
    env.update(
        FLOWSENTRY_DB=str(tmp / f"{capture}.db"),
        FLOWSENTRY_MEDIA_DIR=str(clip.parent),
        FLOWSENTRY_PORT=str(port),
        FLOWSENTRY_DEMO="0",
        FLOWSENTRY_MAX_STREAMS="256",
        FLOWSENTRY_LOG_LEVEL="warning",
        FLOWSENTRY_WORKER_PROCESSES=str(args.worker_processes),
        FLOWSENTRY_CAPTURE=capture,
    )
    env.update({f"FLOWSENTRY_{k.upper()}": v for k, v in args.set})
    server = subprocess.Popen([sys.executable, "-m", "service"], env=env)
    base = f"http://127.0.0.1:{port}"
    rows = []
    try:
        for _ in range(300):
            try:
                if httpx.get(base + "/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        time.sleep(1.0)
        _, idle_rss = proc_stats(server.pid)
        for n in levels:
            print(f"{capture}: {n} stream(s) ...", file=sys.stderr)
            row = run_level(base, server.pid, n, args.seconds, args.warmup, clip.name)
            row["capture"] = capture
            row["rss_mb_per_stream"] = (row["rss_mb"] - idle_rss / 2**20) / n
            rows.append(row)
            time.sleep(1.0)
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(30)
    return idle_rss / 2**20, rows


def setting(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name, value


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--streams", default="1,2,4,8,12", help="comma-separated N values")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--warmup", type=float, default=3.0)
    ap.add_argument("--size", type=parse_size, default=(384, 288), help="WxH of the H.264 clip")
    ap.add_argument("--capture", default="pyav", help="pyav, opencv, or both: pyav,opencv")
    ap.add_argument("--worker-processes", type=int, default=0, help="0 = the service default")
    ap.add_argument(
        "--set",
        type=setting,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="another service setting, e.g. decode_threads=2 (FLOWSENTRY_DECODE_THREADS)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    levels = [int(v) for v in args.streams.split(",")]
    captures = args.capture.split(",")
    if not set(captures) <= {"pyav", "opencv"}:
        sys.exit(f"error: --capture: pyav and/or opencv, got {args.capture!r}")
    with tempfile.TemporaryDirectory() as tmp:
        media = Path(tmp) / "media"
        media.mkdir()
        print(f"transcoding PETS09 to {args.size[0]}x{args.size[1]} H.264 ...", file=sys.stderr)
        clip = pets_h264(media, args.size)
        idle, rows = {}, []
        for capture in captures:
            idle[capture], more = run_service(Path(tmp), clip, capture, levels, args)
            rows += more
    if args.json:
        print(json.dumps({"idle_rss_mb": idle, "rows": rows}, indent=2))
        return
    w, h = args.size
    if args.set:
        print("settings: " + ", ".join(f"{k}={v}" for k, v in args.set))
    idle_text = ", ".join(f"{c} {v:.0f} MB" for c, v in idle.items())
    print(f"{w}x{h} H.264; idle service RSS (API process): {idle_text}; {os.cpu_count()} CPUs\n")
    print("| capture | streams | real-time | fps out min / mean | drops max | publish p50 / p99 ms "
          "| client p50 / p99 ms | CPU %/stream | RSS MB/stream | RSS MB total |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['capture']} | {r['streams']} | {r['realtime_streams']} | "
            f"{r['fps_out_min']:.1f} / {r['fps_out_mean']:.1f} | {r['dropped_pct_max']:.1f}% | "
            f"{r['publish_p50_ms']:.1f} / {r['publish_p99_ms']:.1f} | "
            f"{r['client_p50_ms']:.1f} / {r['client_p99_ms']:.1f} | "
            f"{r['cpu_pct_per_stream']:.1f} | {r['rss_mb_per_stream']:.1f} | {r['rss_mb']:.0f} |"
        )


if __name__ == "__main__":
    main()

"""Smoke test of a running flowsentry container (standard library only, so it runs with any
python3): /healthz answers, a stream is listed (the demo, or compose's camera simulator),
and the first stream's WebSocket delivers frame messages with tracks.

Usage: python3 docker/smoke.py http://127.0.0.1:18080 [--timeout 120] [--key-command CMD]

The image binds 0.0.0.0, so the service requires an API key, generated at its first start
in /data/api_key (docs/service.md, "Authentication"): ``--key-command`` is the command
that prints it (``podman exec NAME cat /data/api_key``), run once /healthz answers.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shlex
import socket
import struct
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from urllib.parse import urlsplit


def get_json(url: str, headers: dict[str, str] | None = None) -> object:
    request = urllib.request.Request(url, headers=headers or {})
    with urllib.request.urlopen(request, timeout=5) as r:
        return json.loads(r.read())


def ws_messages(url: str, timeout_s: float, headers: dict[str, str]) -> Iterator[str]:
    """Yield the text messages of a WebSocket (RFC 6455 client: handshake, unmasked
    server frames; enough for a smoke test)."""
    u = urlsplit(url)
    sock = socket.create_connection((u.hostname, u.port or 80), timeout=timeout_s)
    key = base64.b64encode(os.urandom(16)).decode()
    path = u.path + (f"?{u.query}" if u.query else "")
    extra = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
    sock.sendall(
        (
            f"GET {path} HTTP/1.1\r\nHost: {u.netloc}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
            f"{extra}\r\n"
        ).encode()
    )
    buf = b""
    while b"\r\n\r\n" not in buf:
        buf += sock.recv(4096)
    head, buf = buf.split(b"\r\n\r\n", 1)
    if b" 101 " not in head.split(b"\r\n")[0]:
        raise RuntimeError(f"WebSocket handshake refused: {head[:80]!r}")

    def need(n: int) -> bytes:
        nonlocal buf
        while len(buf) < n:
            chunk = sock.recv(65536)
            if not chunk:
                raise RuntimeError("WebSocket closed")
            buf += chunk
        out, buf = buf[:n], buf[n:]
        return out

    while True:
        b0, b1 = need(2)
        length = b1 & 0x7F
        if length == 126:
            (length,) = struct.unpack(">H", need(2))
        elif length == 127:
            (length,) = struct.unpack(">Q", need(8))
        payload = need(length)
        if b0 & 0x0F == 0x8:
            return
        if b0 & 0x0F == 0x9:  # ping: answer (uvicorn closes a client that does not, 40 s)
            mask = os.urandom(4)
            masked = bytes(c ^ mask[i % 4] for i, c in enumerate(payload))
            sock.sendall(bytes([0x8A, 0x80 | len(payload)]) + mask + masked)
        if b0 & 0x0F == 0x1:
            yield payload.decode()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("base")
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--key-command", help="a command that prints the service's API key")
    args = ap.parse_args()
    t0 = time.monotonic()
    while True:
        try:
            if get_json(args.base + "/healthz") == {"status": "ok"}:
                break
        except OSError:
            pass
        if time.monotonic() - t0 > args.timeout:
            print("FAIL: /healthz did not answer", file=sys.stderr)
            return 1
        time.sleep(0.5)
    print(f"healthz ok after {time.monotonic() - t0:.1f} s")
    headers = {}
    if args.key_command:
        key = subprocess.run(
            shlex.split(args.key_command), capture_output=True, text=True, check=True
        ).stdout.strip()
        headers["Authorization"] = f"Bearer {key}"
        print(f"API key read with {args.key_command!r} ({len(key)} characters)")
        try:
            get_json(args.base + "/v1/streams")
            print("FAIL: /v1/streams answered without the API key", file=sys.stderr)
            return 1
        except urllib.error.HTTPError as e:
            print(f"without the key /v1/streams answers {e.code}")
    streams = get_json(args.base + "/v1/streams", headers)["streams"]  # type: ignore[index]
    print("streams:", [(s["name"], s["url"], s["state"]) for s in streams])
    if not streams:
        print("FAIL: no stream (the demo, or the one FLOWSENTRY_STREAMS names)", file=sys.stderr)
        return 1
    ws_url = args.base.replace("http://", "ws://") + f"/v1/streams/{streams[0]['id']}/ws"
    frames = with_tracks = 0
    for text in ws_messages(ws_url, args.timeout, headers):
        m = json.loads(text)
        if m["type"] == "frame":
            frames += 1
            with_tracks += bool(m["tracks"])
            if with_tracks >= 10:
                tracks = [(t["id"], t["state"]) for t in m["tracks"]]
                print(
                    f"websocket ok: {frames} frame messages, {with_tracks} with tracks; last: "
                    f"frame {m['frame_index']}, tracks {tracks}, latency {m['latency_ms']} ms"
                )
                return 0
        if time.monotonic() - t0 > args.timeout:
            break
    print(f"FAIL: {frames} frames, {with_tracks} with tracks", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())

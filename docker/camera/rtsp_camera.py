"""A real RTSP camera: Debian's gst-rtsp-server serving a live, moving test pattern (a ball
sweeping over the picture, H.264) at ``rtsp://ADDRESS:PORT/test``.

One program for three users: the service tests and ``benchmarks/soak.py`` run it under the
system Python (``/usr/bin/python3``, which has the GObject bindings; the project's venv does
not), and the compose file's camera simulator runs it in its image (``docker/camera``).
Prints ``PORT <n>`` on stdout once it listens. ``--port 0`` picks a free port; give the same
port again to restart a killed server in place.
"""

import argparse
import sys

import gi

gi.require_version("Gst", "1.0")
gi.require_version("GstRtspServer", "1.0")
from gi.repository import GLib, Gst, GstRtspServer  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--address", default="127.0.0.1", help="0.0.0.0 in a container")
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--fps", type=int, default=25)
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    Gst.init(None)
    server = GstRtspServer.RTSPServer()
    server.set_address(args.address)
    server.set_service(str(args.port))
    factory = GstRtspServer.RTSPMediaFactory()
    factory.set_launch(
        f"( videotestsrc is-live=true pattern=ball motion=sweep "
        f"! video/x-raw,width={w},height={h},framerate={args.fps}/1 "
        f"! x264enc tune=zerolatency speed-preset=ultrafast key-int-max={args.fps} "
        f"! rtph264pay name=pay0 pt=96 config-interval=1 )"
    )
    # Each client gets its own pipeline. Shared media aborted the server about once in 15
    # starts of four clients at once, two over UDP and two over TCP (Debian 12's
    # gst-rtsp-server: "rtsp-media.c:2766:gst_rtsp_media_get_rates: assertion failed";
    # CI, 2026-12-21); unshared, 43 such starts in a row ran clean.
    factory.set_shared(False)
    server.get_mount_points().add_factory("/test", factory)
    if server.attach(None) == 0:
        sys.exit("rtsp_server: could not bind")
    print(f"PORT {server.get_bound_port()}", flush=True)
    GLib.MainLoop().run()


if __name__ == "__main__":
    main()

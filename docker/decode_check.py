"""Run inside the image: PyAV is installed for this architecture and the service's decoding
path works there (encodes a short MPEG-4 clip with PyAV's FFmpeg, decodes it with
``service.av_source.AvSource``). Prints what it found; exits 1 on a failure."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import av
import numpy as np

from service.av_source import AvSource


def main() -> int:
    path = Path(tempfile.mkdtemp()) / "check.mp4"
    with av.open(str(path), "w") as out:
        stream = out.add_stream("mpeg4", rate=25)
        stream.width, stream.height, stream.pix_fmt = 1280, 720, "yuv420p"
        rng = np.random.default_rng(0)
        for _ in range(10):
            image = rng.integers(0, 255, (720, 1280, 3), dtype=np.uint8)
            out.mux(stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")))
        out.mux(stream.encode(None))
    src = AvSource.for_file(path, decoder="h264_v4l2m2m")
    src.open()
    frames = []
    while (frame := src.read()) is not None:
        frames.append(frame)
    src.close()
    hw = "h264_v4l2m2m" in av.codecs_available
    print(
        f"PyAV {av.__version__}: {len(frames)} frames, luma {frames[0].image.shape}, "
        f"decoder {src.decoder!r}; h264_v4l2m2m in its FFmpeg: {hw}"
    )
    return 0 if len(frames) == 10 and frames[0].image.shape == (240, 426) else 1


if __name__ == "__main__":
    sys.exit(main())

# syntax=docker/dockerfile:1
# The camera simulator of compose.yaml: docker/camera/rtsp_camera.py (Debian's
# gst-rtsp-server), a ball sweeping over a 640x480 picture at rtsp://camera:8554/test, H.264.
# Built from Debian's packages, so that it needs no registry image (none can be pulled on
# the development machines); the service tests run the same program.
ARG BASE=debian:bookworm-slim
FROM ${BASE}
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      python3 python3-gi gir1.2-gst-rtsp-server-1.0 gstreamer1.0-plugins-base \
      gstreamer1.0-plugins-good gstreamer1.0-plugins-ugly \
 && rm -rf /var/lib/apt/lists/*
COPY docker/camera/rtsp_camera.py /usr/local/bin/rtsp_camera.py
USER 10002:10002
EXPOSE 8554
CMD ["python3", "/usr/local/bin/rtsp_camera.py", "--address", "0.0.0.0", "--port", "8554", \
     "--size", "640x480"]

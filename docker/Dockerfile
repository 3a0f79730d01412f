# syntax=docker/dockerfile:1
# flowsentry service image, linux/arm64 (Raspberry Pi 4) and linux/amd64.
#   docker buildx build --platform linux/arm64,linux/amd64 -f docker/Dockerfile -t flowsentry .
# BASE must provide python3 (>= 3.11) with the venv module; docker/build-local.sh builds it
# from a debootstrapped Debian bookworm instead of the official image.
ARG BASE=python:3.11-slim-bookworm

FROM ${BASE} AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONDONTWRITEBYTECODE=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY tracker ./tracker
COPY service ./service
# Only the service's runtime dependencies (numpy, OpenCV headless, FastAPI stack); wheels
# exist for both architectures, so nothing is compiled. Behind a TLS-intercepting proxy, pass
# its CA bundle as a build secret (it stays out of the image):
#   --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt
RUN --mount=type=secret,id=ca \
    python3 -m venv /opt/flowsentry \
 && if [ -s /run/secrets/ca ]; then export PIP_CERT=/run/secrets/ca; fi \
 && /opt/flowsentry/bin/pip install --no-cache-dir ".[service]" \
 && find /opt/flowsentry -name '__pycache__' -prune -exec rm -rf {} + \
 && rm -rf /opt/flowsentry/lib/python3*/site-packages/pip \
           /opt/flowsentry/lib/python3*/site-packages/setuptools

FROM ${BASE}
ARG UID=10001
# video: access to V4L2 cameras (device:///dev/videoN) when passed with --device.
RUN useradd --uid "${UID}" --user-group --groups video --no-create-home \
      --home-dir /data --shell /usr/sbin/nologin flowsentry \
 && mkdir -p /data /media/flowsentry \
 && chown flowsentry:flowsentry /data /media/flowsentry
COPY --from=build /opt/flowsentry /opt/flowsentry
ENV PATH=/opt/flowsentry/bin:${PATH} \
    PYTHONUNBUFFERED=1 \
    FLOWSENTRY_HOST=0.0.0.0 \
    FLOWSENTRY_PORT=8000 \
    FLOWSENTRY_DB=/data/streams.db \
    FLOWSENTRY_MEDIA_DIR=/media/flowsentry
USER ${UID}:${UID}
WORKDIR /data
VOLUME ["/data", "/media/flowsentry"]
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
  CMD ["flowsentry", "--healthcheck"]
CMD ["flowsentry"]

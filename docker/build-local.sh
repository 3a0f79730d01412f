#!/usr/bin/env bash
# Builds the arm64 (Raspberry Pi 4) image from docker/Dockerfile on a Debian 12 machine with
# no Docker engine and no registry, and smoke-tests it under qemu:
#   1. debootstrap a Debian bookworm arm64 root with python3 (cached in $CACHE and as the
#      podman image $BASE_TAG, so later runs skip it),
#   2. podman build --arch arm64 with BASE=$BASE_TAG,
#   3. podman run it; docker/smoke.py checks /healthz, the demo stream and its WebSocket.
# Needs root (apt-get, mount, chroot). Prints the image size and the start-up time.
#   docker/build-local.sh            # arm64
#   ARCH=amd64 docker/build-local.sh # native, faster
set -euo pipefail
cd "$(dirname "$0")/.."

ARCH=${ARCH:-arm64}
CACHE=${FLOWSENTRY_BUILD_CACHE:-/var/cache/flowsentry-build}
ROOT="$CACHE/debian-$ARCH"
BASE_TAG="localhost/debian-$ARCH:bookworm-python3"
IMAGE="localhost/flowsentry:$ARCH"
PORT=${SMOKE_PORT:-18080}
PODMAN=(podman --storage-driver vfs)
step() { printf '\n== %s (%(%H:%M:%S)T)\n' "$*" -1; }

[ "$(id -u)" -eq 0 ] || { echo "build-local.sh needs root" >&2; exit 2; }

# shellcheck source=docker/base.sh
. docker/base.sh
ensure_base

step "build $IMAGE from docker/Dockerfile"
t0=$(date +%s)
# The host's CA bundle goes in as a build secret: it holds the CA of a TLS-intercepting
# proxy where there is one (as on the development machines), and is never stored in a layer.
CA_BUNDLE=${CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}
secret=(); [ -s "$CA_BUNDLE" ] && secret=(--secret "id=ca,src=$CA_BUNDLE")
# --format docker: the OCI format has no HEALTHCHECK.
"${PODMAN[@]}" build --format docker --arch "$ARCH" --isolation chroot --network host "${secret[@]}" \
  --build-arg BASE="$BASE_TAG" -f docker/Dockerfile -t "$IMAGE" .
echo "build took $(( $(date +%s) - t0 )) s"
size=$("${PODMAN[@]}" image inspect "$IMAGE" --format '{{.Size}}')
base_size=$("${PODMAN[@]}" image inspect "$BASE_TAG" --format '{{.Size}}')
echo "image $IMAGE: $((size / 1000000)) MB ($((base_size / 1000000)) MB of it the base)"

step "smoke test (container on 127.0.0.1:$PORT)"
# Inside a private mount namespace, without the cgroup v1 'unified' mount podman trips on.
unshare --mount --propagation private bash -euo pipefail -c '
  umount /sys/fs/cgroup/unified 2>/dev/null || true
  podman=(podman --storage-driver vfs)
  "${podman[@]}" rm -f fs-smoke >/dev/null 2>&1 || true
  t0=$(date +%s%N)
  "${podman[@]}" run -d --name fs-smoke --network host --ulimit nofile=1024:1024 \
    --ulimit nproc=1024:1024 -e FLOWSENTRY_PORT='"$PORT"' '"$IMAGE"' >/dev/null
  status=0
  python3 docker/smoke.py http://127.0.0.1:'"$PORT"' --timeout 300 \
    --key-command "podman --storage-driver vfs exec fs-smoke cat /data/api_key" || status=$?
  echo "podman run -> smoke test done: $(( ($(date +%s%N) - t0) / 1000000 )) ms (under qemu if cross-arch)"
  "${podman[@]}" exec fs-smoke flowsentry --healthcheck && echo "HEALTHCHECK command: ok"
  "${podman[@]}" inspect fs-smoke --format "healthcheck in image: {{.Config.Healthcheck.Test}}"
  "${podman[@]}" exec fs-smoke id
  "${podman[@]}" cp docker/decode_check.py fs-smoke:/tmp/decode_check.py
  "${podman[@]}" exec fs-smoke /opt/flowsentry/bin/python /tmp/decode_check.py || status=$?
  t0=$(date +%s%N)
  "${podman[@]}" stop -t 30 fs-smoke >/dev/null
  echo "podman stop (SIGTERM -> exit): $(( ($(date +%s%N) - t0) / 1000000 )) ms"
  "${podman[@]}" logs fs-smoke 2>&1 | tail -4
  "${podman[@]}" rm -f fs-smoke >/dev/null
  exit $status
'
step "done: $IMAGE built and smoke-tested"

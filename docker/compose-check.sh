#!/usr/bin/env bash
# Runs docker/compose.yaml on this machine (no Docker engine: podman + podman-compose from
# Debian) and checks it end to end:
#   1. builds both images natively (the service from docker/Dockerfile, the camera simulator
#      from docker/camera/Dockerfile) on the debootstrapped Debian base of build-local.sh,
#   2. podman-compose up -d, the two containers on the compose network,
#   3. docker/smoke.py: /healthz answers, the API refuses requests without the key the
#      service generated in its data volume and takes them with it, the stream "camera
#      simulator" is listed, and its WebSocket delivers frames with tracks (the tracker
#      sees the simulated camera's ball),
#   4. the service restarted: the same key, read from the volume, still works,
#   5. podman-compose down -v.
# Needs root. Prints the timings; its last output is in docs/docker.md.
set -euo pipefail
cd "$(dirname "$0")/.."

ARCH=$(dpkg --print-architecture)
CACHE=${FLOWSENTRY_BUILD_CACHE:-/var/cache/flowsentry-build}
ROOT="$CACHE/debian-$ARCH"
BASE_TAG="localhost/debian-$ARCH:bookworm-python3"
PODMAN=(podman --storage-driver vfs)
step() { printf '\n== %s (%(%H:%M:%S)T)\n' "$*" -1; }

[ "$(id -u)" -eq 0 ] || { echo "compose-check.sh needs root" >&2; exit 2; }
# shellcheck source=docker/base.sh
. docker/base.sh
ensure_base
podman-compose --version 2>/dev/null | tail -1

CA_BUNDLE=${CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}
secret=(); [ -s "$CA_BUNDLE" ] && secret=(--secret "id=ca,src=$CA_BUNDLE")
for spec in "localhost/flowsentry:latest docker/Dockerfile" \
            "localhost/flowsentry-camera:latest docker/camera/Dockerfile"; do
  read -r tag file <<<"$spec"
  step "build $tag from $file"
  t0=$(date +%s)
  "${PODMAN[@]}" build --format docker --isolation chroot --network host "${secret[@]}" \
    --build-arg BASE="$BASE_TAG" -f "$file" -t "$tag" .
  echo "build took $(( $(date +%s) - t0 )) s"
done

step "podman-compose up"
unshare --mount --propagation private bash -euo pipefail -c '
  umount /sys/fs/cgroup/unified 2>/dev/null || true
  compose=(podman-compose --podman-args="--storage-driver vfs" -p flowsentry \
    -f docker/compose.yaml -f docker/compose.check.yaml)
  "${compose[@]}" down -v >/dev/null 2>&1 || true
  t0=$(date +%s%N)
  "${compose[@]}" up -d --no-build
  status=0
  key_cmd="podman --storage-driver vfs exec flowsentry_flowsentry_1 cat /data/api_key"
  python3 docker/smoke.py http://127.0.0.1:8000 --timeout 180 --key-command "$key_cmd" || status=$?
  echo "compose up -> detection over the WebSocket: $(( ($(date +%s%N) - t0) / 1000000 )) ms"
  # The key was generated in the data volume: a restart keeps it (and does not print it).
  key=$($key_cmd)
  "${compose[@]}" restart flowsentry
  python3 docker/smoke.py http://127.0.0.1:8000 --timeout 180 --key-command "$key_cmd" || status=$?
  [ "$($key_cmd)" = "$key" ] && echo "API key kept across the restart" || status=1
  "${compose[@]}" ps
  "${compose[@]}" logs flowsentry 2>&1 | tail -5
  step() { printf "\n== %s (%(%H:%M:%S)T)\n" "$*" -1; }
  step "podman-compose down"
  "${compose[@]}" down -v
  exit $status
'
step "done: compose ran, a detection arrived from the simulated camera"

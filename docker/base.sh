# Shared by build-local.sh and compose-check.sh (sourced): host packages, binfmt for a
# foreign architecture, and the debootstrapped Debian bookworm base image with python3
# (cached in $CACHE and as the podman image $BASE_TAG, so later runs skip it).
# Expects ARCH, CACHE, ROOT, BASE_TAG, PODMAN and step() from the caller.

ensure_base() {
  step "host packages"
  need=()
  for p in podman podman-compose buildah qemu-user-static binfmt-support debootstrap uidmap; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || need+=("$p")
  done
  if ((${#need[@]})); then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  fi
  podman --version

  if [ "$ARCH" != "$(dpkg --print-architecture)" ]; then
    step "binfmt for $ARCH"
    mountpoint -q /proc/sys/fs/binfmt_misc || mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc
    qemu=qemu-aarch64; [ "$ARCH" = arm64 ] || qemu="qemu-$ARCH"
    update-binfmts --enable "$qemu" || true
    grep -q enabled "/proc/sys/fs/binfmt_misc/$qemu"
  fi

  if ! "${PODMAN[@]}" image exists "$BASE_TAG"; then
    step "debootstrap bookworm $ARCH into $ROOT"
    if [ ! -x "$ROOT/usr/bin/python3" ]; then
      rm -rf "$ROOT"
      mkdir -p "$ROOT"
      debootstrap --arch="$ARCH" --variant=minbase --foreign bookworm "$ROOT" http://deb.debian.org/debian
      chroot "$ROOT" /debootstrap/debootstrap --second-stage
      chroot "$ROOT" apt-get update -qq
      DEBIAN_FRONTEND=noninteractive chroot "$ROOT" apt-get install -y -qq --no-install-recommends \
        python3 python3-venv ca-certificates >/dev/null
      chroot "$ROOT" apt-get clean
      rm -rf "$ROOT"/var/lib/apt/lists/*
    fi
    tar -C "$ROOT" -c . | "${PODMAN[@]}" import --arch "$ARCH" - "$BASE_TAG"
  fi
}

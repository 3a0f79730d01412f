# Added by docker/compose-check.sh only (second -f): the development machines' sandbox
# refuses a container's default open-file and process limits (crun: setrlimit EPERM), as
# build-local.sh's podman run does; these are the limits it allows. Not for deployments.
services:
  camera:
    ulimits:
      nofile: {soft: 1024, hard: 1024}
      nproc: {soft: 1024, hard: 1024}
  flowsentry:
    ulimits:
      nofile: {soft: 1024, hard: 1024}
      nproc: {soft: 1024, hard: 1024}

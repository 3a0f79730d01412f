# `docker compose -f docker/compose.yaml up` (from the repository root): the service plus a
# camera simulator (docker/camera: Debian's gst-rtsp-server, a moving ball over RTSP), so
# detections show with no camera. Dashboard: http://localhost:8000/
# docker/compose-check.sh runs it here with podman-compose and checks a detection arrives.
name: flowsentry

services:
  camera:
    image: localhost/flowsentry-camera:latest
    build:
      context: ..
      dockerfile: docker/camera/Dockerfile
    restart: unless-stopped

  flowsentry:
    image: localhost/flowsentry:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    depends_on:
      - camera
    ports:
      - "8000:8000"
    environment:
      # Created on first start (the store is empty); later starts restore what is stored.
      FLOWSENTRY_STREAMS: '[{"url": "rtsp://camera:8554/test", "name": "camera simulator"}]'
      FLOWSENTRY_DEMO: "false"
      # The service generates its API key at the first start, in the data volume:
      #   podman exec flowsentry_flowsentry_1 cat /data/api_key
      # FLOWSENTRY_API_KEY: change-me   (or choose one)
    volumes:
      - data:/data
      - media:/media/flowsentry
    restart: unless-stopped

volumes:
  data:
  media:

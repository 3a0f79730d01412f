# `docker compose -f docker/compose.yaml up` (from the repository root): the service plus a
# camera simulator (MediaMTX) serving a looped clip over RTSP, so detections show with no
# camera. Dashboard: http://localhost:8000/
name: flowsentry

services:
  # Writes the synthetic demo clip (walkers, a stop, an occluder) once into the media volume.
  demo-clip:
    image: flowsentry:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["flowsentry", "--write-demo-clip", "/media/flowsentry/demo.mp4"]
    volumes:
      - media:/media/flowsentry
    restart: "no"

  camera:
    image: bluenviron/mediamtx:latest-ffmpeg
    depends_on:
      demo-clip:
        condition: service_completed_successfully
    volumes:
      - media:/media/flowsentry:ro
      - ./mediamtx.yml:/mediamtx.yml:ro
    restart: unless-stopped

  flowsentry:
    image: flowsentry:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    depends_on:
      - camera
    ports:
      - "8000:8000"
    environment:
      # Created on first start (the store is empty); later starts restore what is stored.
      FLOWSENTRY_STREAMS: '[{"url": "rtsp://camera:8554/cam", "name": "camera simulator"}]'
      FLOWSENTRY_DEMO: "false"
      # FLOWSENTRY_API_KEY: change-me
    volumes:
      - data:/data
      - media:/media/flowsentry
    restart: unless-stopped

volumes:
  data:
  media:

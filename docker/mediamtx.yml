# Camera simulator for compose.yaml: publishes the demo clip, looped, at rtsp://camera:8554/cam.
rtspTransports: [tcp]
paths:
  cam:
    runOnInit: >
      ffmpeg -re -stream_loop -1 -i /media/flowsentry/demo.mp4
      -c:v libx264 -preset ultrafast -tune zerolatency -g 25 -pix_fmt yuv420p
      -f rtsp rtsp://localhost:8554/cam
    runOnInitRestart: yes

# campos with its database on a named volume; the demo profile adds a simulated RTSP camera.
#   docker compose -p campos -f docker/compose.yaml up -d --build          the service on :8080
#   docker compose -p campos -f docker/compose.yaml --profile demo up -d   plus the camera
# (-p campos names the project, and so the volume campos_campos-data; the file sets no name so
# that Debian 12's docker-compose 1.29 reads it as well as Compose v2 does.)
# Set CAMPOS_API_TOKEN (in the environment or an .env file beside this file) before exposing the
# port beyond this machine. docs/deployment.md has the rest.
services:
  campos:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: ${CAMPOS_IMAGE:-campos:latest}
    restart: unless-stopped
    ports:
      - "${CAMPOS_PORT:-8080}:8080"
    volumes:
      - campos-data:/data
    environment:
      CAMPOS_API_TOKEN: ${CAMPOS_API_TOKEN:-}
      CAMPOS_LOG_LEVEL: ${CAMPOS_LOG_LEVEL:-info}
      CAMPOS_RETENTION_DAYS: ${CAMPOS_RETENTION_DAYS:-30}
      CAMPOS_STREAM_RATE: ${CAMPOS_STREAM_RATE:-10}
    # SIGTERM flushes the tracks to the database before campos exits; give it the time.
    stop_grace_period: 30s
    ulimits:
      nofile: 20000
      nproc: 32768
    # A V4L2 camera on the host: uncomment, and name the device in the camera's URL (v4l2:///dev/video0).
    # devices:
    #   - /dev/video0:/dev/video0
    # group_add:
    #   - video

  simcam:
    profiles: [demo]
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: simcam
    image: ${CAMPOS_SIMCAM_IMAGE:-campos-simcam:latest}
    restart: unless-stopped
    depends_on:
      campos:
        condition: service_healthy
    environment:
      CAMPOS_URL: http://campos:8080
      CAMPOS_API_TOKEN: ${CAMPOS_API_TOKEN:-}
      SIMCAM_URL: rtsp://simcam:8554/cam
    ulimits:
      nofile: 20000
      nproc: 32768

volumes:
  campos-data:

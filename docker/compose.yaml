# A simulated vehicle and a MAVSDK mission flown against it; the build's verdict is the mission's:
#   docker compose -f docker/compose.yaml up --build --exit-code-from mission
# (podman-compose reads the same file.) BASE_IMAGE picks another base image with Python >= 3.11.
services:
  vehicle:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        BASE_IMAGE: ${BASE_IMAGE:-python:3.12-slim}
    image: ${MAVQUAD_IMAGE:-mavquad:latest}
    command: ["--speedup", "5", "--log-dir", "/tmp/mavquad-logs"]

  mission:
    image: ${MAVQUAD_IMAGE:-mavquad:latest}
    depends_on: [vehicle]
    entrypoint: ["python", "-m", "ground_scripts.mission", "--connect", "udpout://vehicle:14580",
                 "--connect-timeout", "60"]

  # Your own MAVSDK script, from a mounted folder:
  #   docker compose -f docker/compose.yaml run --rm my-script
  my-script:
    image: ${MAVQUAD_IMAGE:-mavquad:latest}
    profiles: ["custom"]
    depends_on: [vehicle]
    volumes: ["./scripts:/scripts:ro"]
    entrypoint: ["python", "/scripts/my_mission.py", "--connect", "udpout://vehicle:14580"]

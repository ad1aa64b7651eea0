# Example workflow (not enabled in this repository): fly the mission in containers on every push.
name: mission
on: [push, pull_request]
jobs:
  fly:
    runs-on: ubuntu-latest
    timeout-minutes: 20
    steps:
      - uses: actions/checkout@v4
      - name: Build the vehicle image
        run: docker build -t mavquad -f docker/Dockerfile .
      - name: Fly the mission against it (the job fails when the flight fails)
        run: docker compose -f docker/compose.yaml up --exit-code-from mission
      - name: Or fly your own script from the host
        run: |
          docker run -d --name vehicle --network host mavquad --speedup 5
          pip install .  # mavquad and its ground scripts (MAVSDK included)
          python docker/scripts/my_mission.py --connect udpin://0.0.0.0:14540
          docker rm -f vehicle

# trirotor-sil: one image for every process of the stack (tri-sil, tri-sim, tri-autopilot, tri-gcs),
# plus MAVProxy as an optional ground station. Built by docker/compose.yaml with the repository root
# as context:
#     docker build -f docker/Dockerfile -t trirotor-sil .
#     docker run --rm -it -p 14550:14550/udp trirotor-sil tri-sil --mavlink udpin:0.0.0.0:14550
# No container engine runs on this project's machines: tests/test_docker_files.py checks this file and
# compose.yaml statically (every command a real entry point with real flags, ports consistent).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    MAVLINK20=1 \
    TRI_PARAMS_FILE=/home/tri/params.yaml

WORKDIR /opt/trirotor-sil
COPY pyproject.toml README.md ./
COPY airframes/ airframes/
COPY autopilot/ autopilot/
COPY simulator/ simulator/
COPY gcs_tools/ gcs_tools/
COPY mavlink_dialect/ mavlink_dialect/

# WITH_MAVPROXY=0 leaves MAVProxy out (the compose file's optional ground station needs it)
ARG WITH_MAVPROXY=1
RUN pip install --no-cache-dir . \
 && if [ "$WITH_MAVPROXY" = "1" ]; then pip install --no-cache-dir "MAVProxy>=1.8.70"; fi \
 && tri-sil --help > /dev/null \
 && tri-sim --help > /dev/null \
 && tri-autopilot --help > /dev/null \
 && tri-gcs --help > /dev/null

# parameters persist to $TRI_PARAMS_FILE, in the user's home: the installed airframes stay read-only
RUN useradd --create-home --uid 1000 tri
USER tri

# 4560: the sim link (TCP); 7447: the zenoh router; 14550: ground stations (UDP)
EXPOSE 4560/tcp 7447/tcp 14550/udp
CMD ["tri-sil", "--help"]

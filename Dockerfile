# LEGS dashboard: `legs serve` on the simulated robot, console and API on 8000, 3D view on 8080.
#   docker build -t legs .
#   docker run -p 8000:8000 -p 8080:8080 -v legs-data:/data legs
# The operator token: LEGS_TOKEN if set, else the file LEGS_TOKEN_FILE names (default
# /data/legs-token on the volume, made with a random token at the first start and printed in the
# logs), e.g. a Docker secret: --secret legs_token -e LEGS_TOKEN_FILE=/run/secrets/legs_token.
# Recordings go to /data/legs-recordings.sqlite on the same volume. Runs as the user `legs`, not root.
# Size: about 2.9 GB (torch's CPU build is 0.75 GB of the 2.7 GB of packages, python:3.11-slim 0.13 GB).
FROM python:3.11-slim

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin legs \
 && mkdir /data && chown legs:legs /data

WORKDIR /app
COPY pyproject.toml README.md ./
COPY legs_core ./legs_core
COPY robot_bridge ./robot_bridge
COPY server ./server
COPY frontend ./frontend

# As `make setup` installs (README, "Installing by hand"): torch's CPU build first (PyTorch's CPU
# index, else the default index), mediapipe and rapidocr without their OpenCV (it clashes with
# opencv-python-headless), then LEGS.
RUN python -c "import urllib.request as u; u.urlopen('https://download.pytorch.org/whl/cpu/torch/', timeout=5)" 2>/dev/null \
      && python -m pip install --no-cache-dir --index-url https://download.pytorch.org/whl/cpu torch==2.13.0 \
      || python -m pip install --no-cache-dir torch==2.13.0
RUN python -m pip install --no-cache-dir --no-deps mediapipe==1.2.3 rapidocr-onnxruntime==1.4.4 \
 && python -m pip install --no-cache-dir -e '.[all]'

ENV LEGS_DB=/data/legs-recordings.sqlite \
    LEGS_TOKEN_FILE=/data/legs-token
VOLUME /data
USER legs
EXPOSE 8000 8080

HEALTHCHECK --interval=15s --timeout=5s --start-period=90s --retries=3 \
  CMD python -c "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"

CMD ["legs", "serve", "--host", "0.0.0.0", "--port", "8000", "--viser-port", "8080"]

# LEGS dashboard: `legs serve` on the simulated robot, console and API on 8000, 3D view on 8080.
#   docker build -t legs . && docker run -p 8000:8000 -p 8080:8080 -e LEGS_TOKEN=change-me legs
# Installed as `make setup` installs, less the dev tools. The operator token: LEGS_TOKEN, or the logs.
FROM python:3.11-slim

WORKDIR /app
COPY pyproject.toml README.md ./
COPY legs_core ./legs_core
COPY robot_bridge ./robot_bridge
COPY server ./server
COPY frontend ./frontend

# As `make setup` installs: torch first and pinned (an unpinned torch pulls a CUDA build of several
# GB), mediapipe and rapidocr without their OpenCV (it clashes with opencv-python-headless), then LEGS.
RUN python -m pip install --no-cache-dir torch==2.13.0 \
 && python -m pip install --no-cache-dir --no-deps mediapipe==1.2.3 rapidocr-onnxruntime==1.4.4 \
 && python -m pip install --no-cache-dir -e '.[all]'

ENV LEGS_DB=/data/legs-recordings.sqlite
VOLUME /data
EXPOSE 8000 8080

HEALTHCHECK --interval=15s --timeout=5s --start-period=90s --retries=3 \
  CMD python -c "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"

CMD ["legs", "serve", "--host", "0.0.0.0", "--port", "8000", "--viser-port", "8080"]

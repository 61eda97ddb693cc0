# LEGS dashboard: `legs serve` on the simulated robot, console and API on 8000, 3D view on 8080.
#   docker build -t legs . && docker run -p 8000:8000 -p 8080:8080 -e LEGS_TOKEN=change-me legs
# The install steps are the README's; the operator token is LEGS_TOKEN, or printed in the logs.
FROM python:3.11-slim

WORKDIR /app
COPY pyproject.toml README.md ./
COPY legs_core ./legs_core
COPY robot_bridge ./robot_bridge
COPY server ./server
COPY frontend ./frontend

# torch first and pinned: an unpinned torch pulls a CUDA build of several GB
RUN python -m pip install --no-cache-dir torch==2.13.0 \
 && python -m pip install --no-cache-dir -e '.[all]'

ENV LEGS_DB=/data/legs-recordings.sqlite
VOLUME /data
EXPOSE 8000 8080

HEALTHCHECK --interval=15s --timeout=5s --start-period=90s --retries=3 \
  CMD python -c "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"

CMD ["legs", "serve", "--host", "0.0.0.0", "--port", "8000", "--viser-port", "8080"]

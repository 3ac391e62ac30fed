# motion-transfer: the REST API (port 8000) and the 3D scene (port 8080) in one process.
#
#   docker build -t motion-transfer .
#   docker run --rm -p 8000:8000 -p 8080:8080 -v motion-transfer-data:/data \
#       -e MOTION_TRANSFER_TOKEN="$(openssl rand -hex 16)" motion-transfer
#
# The server binds 0.0.0.0 inside the container, so it refuses to start without a token (writes
# then need "Authorization: Bearer <token>"). To publish on the host's loopback only, without a
# token: -p 127.0.0.1:8000:8000 -p 127.0.0.1:8080:8080 and append
# "motion-transfer serve --host 0.0.0.0 --allow-remote-without-token" to the command.
#
# then open http://localhost:8000/ (landing page, /docs, /scene). The scene link redirects to
# port 8080 on the same host name, so publish both ports under the same numbers.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MOTION_TRANSFER_DATA_DIR=/data

COPY . /src
# A regular install: the shipped demonstrations, presets (assets/) and the landing page
# (static/) go to /usr/local/share/motion-transfer with the package, so the source can go.
# warm_up compiles the planner's numba kernels into the package's cache (~10 s, once) so that
# no request pays for it.
RUN pip install /src \
    && rm -rf /src \
    && python -c "from planner.resolved_rate import warm_up; warm_up()" \
    && useradd --create-home --uid 10001 app \
    && mkdir -p /data \
    && chown app /data

WORKDIR /home/app

USER app
VOLUME ["/data"]
EXPOSE 8000 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"
CMD ["motion-transfer", "serve", "--host", "0.0.0.0"]

# syntax=docker/dockerfile:1
# Streamline GCS image: `gcs serve` on port 8000, health at /api/health.
# Build from the repository root:  docker build -f docker/Dockerfile -t streamline-gcs .
# The project is installed with `make setup`, the same target (and pip commands) used on a
# workstation, so the image and `make test` exercise one install path.
ARG PYTHON_IMAGE=python:3.11-slim-bookworm
FROM ${PYTHON_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1

# make runs the install; libstdc++6 for the mavsdk and jsbsim native wheels. No C compiler:
# setup.py's optional kernels (sim_bridge/_hotloop.c) are skipped and an embedded simulator
# (`gcs serve --sim`) runs their pure-Python reference, the same bits a little slower.
RUN apt-get update \
    && apt-get install -y --no-install-recommends make libstdc++6 \
    && rm -rf /var/lib/apt/lists/*

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin gcs \
    && mkdir /app && chown gcs:gcs /app
WORKDIR /app

# docker/Dockerfile.dockerignore limits the context to the project's own sources.
COPY --chown=gcs:gcs . /app

USER gcs
RUN make setup PYTHON=python3
ENV PATH=/app/.venv/bin:$PATH

EXPOSE 8000 14540/udp 14550/udp
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"]
CMD ["gcs", "serve", "--host", "0.0.0.0", "--port", "8000"]

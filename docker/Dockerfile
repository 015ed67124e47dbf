# uavplan service image. See docker/README.md for the full story.
#
# Default path (for anyone who can pull from a registry):
#   docker build -f docker/Dockerfile -t uavplan .
# runs a normal multi-stage build: a Rust stage builds the wheel with maturin and a
# slim Python stage installs it. No flags are needed.
#
# Prebuilt-wheel path (offline machines, CI here): build the wheel on the host, then
#   docker build -f docker/Dockerfile --build-arg WHEEL_SOURCE=prebuilt \
#       --build-arg PYTHON_IMAGE=localhost/debian-base:bookworm -t uavplan WHEEL_DIR
# where WHEEL_DIR, the build context, holds the uavplan-*.whl. The Rust stage is then
# skipped entirely (BuildKit only builds the stages the target needs).
#
# PYTHON_IMAGE may be an official python:3.11-slim image or a bare Debian bookworm
# (e.g. made with debootstrap); python3 is installed from Debian when the base lacks it.
# Bookworm's python3.11 matches the wheel's abi3-py311 tag.
#
# HTTPS inside the build: pass a CA bundle as a build secret when your network needs one
#   --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt
# It is used by pip and cargo during the build and never stored in any layer.
#
# No "# syntax=" line on purpose: it would make BuildKit pull a frontend image from a
# registry. Everything below works with the frontend built into Docker >= 20.10.

ARG RUST_IMAGE=docker.io/library/rust:1-slim-bookworm
ARG PYTHON_IMAGE=docker.io/library/python:3.11-slim-bookworm
# "build": compile the wheel in the Rust stage; "prebuilt": take *.whl from the context.
ARG WHEEL_SOURCE=build

# ---------------------------------------------------------------------------------------
# Wheel, default path: Rust toolchain + maturin (through the project's PEP 517 backend).
FROM ${RUST_IMAGE} AS wheel-build
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1 CARGO_TERM_COLOR=never
RUN set -eux; \
    if ! command -v python3 >/dev/null 2>&1 || ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then \
        apt-get update; \
        apt-get install -y --no-install-recommends python3 python3-venv; \
        rm -rf /var/lib/apt/lists/*; \
    fi; \
    python3 -m venv /opt/build
WORKDIR /src
COPY . /src
RUN --mount=type=secret,id=ca \
    --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    set -eux; \
    if [ -s /run/secrets/ca ]; then \
        export PIP_CERT=/run/secrets/ca CARGO_HTTP_CAINFO=/run/secrets/ca SSL_CERT_FILE=/run/secrets/ca; \
    fi; \
    /opt/build/bin/pip wheel --no-deps --wheel-dir /wheels /src; \
    ls -l /wheels

# Wheel, prebuilt path: the build context is a directory holding the wheel.
FROM scratch AS wheel-prebuilt
ARG WHEEL_DIR=.
COPY ${WHEEL_DIR}/uavplan-*.whl /wheels/

FROM wheel-${WHEEL_SOURCE} AS wheel

# ---------------------------------------------------------------------------------------
# Runtime base: python3 (from the image, or from Debian) and the unprivileged user.
FROM ${PYTHON_IMAGE} AS runtime-base
RUN set -eux; \
    if ! command -v python3 >/dev/null 2>&1; then \
        apt-get update; \
        apt-get install -y --no-install-recommends python3; \
        apt-get clean; \
        rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /var/log/apt /var/log/dpkg.log; \
    fi; \
    python3 -c 'import sys; assert sys.version_info >= (3, 11), sys.version'; \
    groupadd --system --gid 10001 uavplan; \
    useradd --system --uid 10001 --gid uavplan --home-dir /nonexistent --no-create-home \
        --shell /usr/sbin/nologin uavplan

# Install stage: a venv with the wheel and its runtime dependencies from PyPI.
FROM runtime-base AS install
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1
RUN set -eux; \
    if ! python3 -m venv /opt/venv >/dev/null 2>&1; then \
        rm -rf /opt/venv; \
        apt-get update; \
        apt-get install -y --no-install-recommends python3-venv; \
        python3 -m venv /opt/venv; \
    fi
RUN --mount=type=bind,from=wheel,source=/wheels,target=/tmp/wheels \
    --mount=type=secret,id=ca \
    set -eux; \
    if [ -s /run/secrets/ca ]; then export PIP_CERT=/run/secrets/ca; fi; \
    /opt/venv/bin/pip install /tmp/wheels/uavplan-*.whl; \
    /opt/venv/bin/pip check; \
    /opt/venv/bin/python -c 'import uavplan._core'; \
    /opt/venv/bin/pip uninstall -y pip setuptools wheel || true; \
    find /opt/venv/lib -type d -path '*/site-packages/numpy/*' -name tests -prune -exec rm -rf {} +

# ---------------------------------------------------------------------------------------
# Final image: python3 + the venv, nothing else. No compiler, no pip, non-root.
FROM runtime-base AS runtime
COPY --from=install /opt/venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    UAVPLAN_HOST=0.0.0.0 \
    UAVPLAN_PORT=8000 \
    UAVPLAN_WORKERS=1 \
    UAVPLAN_LOG_LEVEL=info \
    UAVPLAN_FORWARDED_ALLOW_IPS=127.0.0.1
LABEL org.opencontainers.image.title="uavplan" \
      org.opencontainers.image.description="UAV path-planning microservice (Rust core, FastAPI front)" \
      org.opencontainers.image.licenses="MIT"
USER 10001:10001
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=15s --retries=3 \
    CMD ["python3", "-c", "import os, sys, urllib.request as r; u = 'http://127.0.0.1:%s/healthz' % os.environ.get('UAVPLAN_PORT', '8000'); sys.exit(0 if r.urlopen(u, timeout=2).status == 200 else 1)"]
# One process: `uavplan serve`, i.e. uvicorn with the service's own settings (UAVPLAN_*: workers,
# log level, trusted proxies, the connection cap, keep-alive and shutdown timeouts; see
# service/uavplan/service/settings.py), so the container runs as `uavplan serve` does anywhere.
# The exec form makes it PID 1, so it gets SIGTERM from `docker stop` / Kubernetes directly.
CMD ["uavplan", "serve"]

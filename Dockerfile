# One image for every mulebot Python service; the command picks the service (see docker-compose.yml):
#   docker build -t mulebot:0.1.0 .
#   docker run --rm mulebot:0.1.0 mulebot --help
# pybullet, numpy and the other dependencies come as manylinux wheels for CPython 3.11: no compiler needed.
#
# BASE_IMAGE is any Debian-like image with Python 3.11, `python3 -m venv` and `useradd` (python:3.11-slim by
# default). PIP_NO_INDEX=1 builds offline from the wheels in deploy/ci/wheelhouse (empty in git), which
# `make compose-test` fills on the host; see docs/deploy.md. The packages go into the venv /opt/mulebot,
# so the image works the same on python:3.11-slim's /usr/local Python and on Debian's /usr/bin/python3.
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
ARG PIP_NO_INDEX=0
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY deploy/ci/wheelhouse /wheelhouse
COPY pyproject.toml README.md ./
COPY mulebot mulebot
COPY robot robot
COPY schemas schemas
COPY services services
COPY sim sim
RUN python3 -m venv /opt/mulebot \
    && PIP_NO_INDEX=${PIP_NO_INDEX} /opt/mulebot/bin/python -m pip install --find-links /wheelhouse .

FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    PATH=/opt/mulebot/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    ZENOH_CONFIG=/etc/mulebot/zenoh/service.json5
COPY --from=build /opt/mulebot /opt/mulebot
COPY deploy/zenoh /etc/mulebot/zenoh
COPY deploy/healthcheck.py /usr/local/bin/mulebot-healthcheck
# A fixed non-root user; /data/recordings belongs to it, so a new named volume mounted there does too.
RUN useradd --system --uid 10001 --create-home --home-dir /home/mulebot mulebot \
    && mkdir -p /data/recordings && chown -R mulebot:mulebot /data
USER mulebot
WORKDIR /data
CMD ["mulebot", "--help"]

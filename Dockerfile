# One image for every mulebot Python service; the command picks the service (see docker-compose.yml):
#   docker build -t mulebot:0.1.0 .
#   docker run --rm mulebot:0.1.0 mulebot --help
# pybullet, numpy and the other dependencies come as manylinux wheels for CPython 3.11: no compiler needed.

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY mulebot mulebot
COPY robot robot
COPY schemas schemas
COPY services services
COPY sim sim
RUN python -m pip install --prefix=/install .

FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    ZENOH_CONFIG=/etc/mulebot/zenoh/service.json5
COPY --from=build /install /usr/local
COPY deploy/zenoh /etc/mulebot/zenoh
# A fixed non-root user; /data/recordings belongs to it, so a new named volume mounted there does too.
RUN useradd --system --uid 10001 --create-home --home-dir /home/mulebot mulebot \
    && mkdir -p /data/recordings && chown -R mulebot:mulebot /data
USER mulebot
WORKDIR /data
CMD ["mulebot", "--help"]

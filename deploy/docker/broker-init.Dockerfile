# syntax=docker/dockerfile:1
# INUS broker-init: one-shot job that writes the broker's password file, ACL and TLS certificate
# (python -m broker.prepare) into the volume that Mosquitto mounts as /mosquitto/secrets.
# Built by docker-compose.yml with the repository root as context.

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
RUN python -m venv /opt/venv
COPY pyproject.toml README.md ./
COPY shared/ shared/
COPY services/ services/
COPY broker/ broker/
RUN /opt/venv/bin/pip install .

FROM python:3.11-slim
RUN groupadd --system --gid 10001 inus \
 && useradd --system --uid 10001 --gid inus --home-dir /app --shell /usr/sbin/nologin inus
COPY --from=build /opt/venv /opt/venv
WORKDIR /app
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1
# Compose runs this job as root so that it can hand the files to the broker's user (uid 1883).
USER inus
HEALTHCHECK NONE
CMD ["python", "-m", "broker.prepare", "--out", "/secrets"]

# syntax=docker/dockerfile:1
# INUS detection: ONNX object detection workers (scale out on a shared subscription)
# Built by docker-compose.yml with the repository root as context.

# --- build: the platform and its Python dependencies in a virtual environment (shared by every image) ---
FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
RUN python -m venv /opt/venv
COPY pyproject.toml README.md ./
COPY shared/ shared/
COPY services/ services/
COPY broker/ broker/
RUN /opt/venv/bin/pip install .

# --- runtime ---
FROM python:3.11-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libgomp1 \
 && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 inus \
 && useradd --system --uid 10001 --gid inus --home-dir /app --shell /usr/sbin/nologin inus
COPY --from=build /opt/venv /opt/venv
WORKDIR /app
COPY --chown=inus:inus models/ models/
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1
USER inus
HEALTHCHECK --interval=15s --timeout=10s --start-period=30s --retries=3 \
  CMD ["python", "-m", "services.stack.probe", "detection"]
CMD ["python", "-m", "services.detection"]

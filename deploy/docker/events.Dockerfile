# syntax=docker/dockerfile:1
# INUS events: Cursor-on-Target to TAK (object events, tracks, USV obstacles, assets)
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
RUN groupadd --system --gid 10001 inus \
 && useradd --system --uid 10001 --gid inus --home-dir /app --shell /usr/sbin/nologin inus
COPY --from=build /opt/venv /opt/venv
WORKDIR /app
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1
USER inus
HEALTHCHECK --interval=15s --timeout=10s --start-period=30s --retries=3 \
  CMD ["python", "-m", "services.stack.probe", "events"]
CMD ["python", "-m", "services.events"]

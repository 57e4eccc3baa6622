# INUS on one host: MongoDB and Mosquitto (official images), the broker's one-shot secrets job, and every
# service built from deploy/docker/. `cp .env.example .env`, fill in the passwords, then `docker compose up -d`;
# add `--profile sim` for the simulated assets, `--profile tak` for Cursor-on-Target to a TAK server. See
# docs/deployment.md. The wiring (accounts, ports, settings) follows services/stack/platform.yaml, and
# tests/unit/deploy/test_platform.py fails on any difference. One port faces the officers: the back end's HTTP
# (workstation, API and /whep/ signalling, proxied to ingest); ingest runs on the host's network so that WebRTC
# media reaches the browsers directly over ICE.
name: inus

# The project network with a fixed subnet: its gateway (the host side) is where host-networked ingest binds its
# WHEP server, so the back end reaches it and nothing outside the host does. Change both here and in
# services/stack/platform.yaml (compose_gateway) if the subnet is taken.
networks:
  default:
    ipam:
      config:
        - subnet: 172.30.89.0/24
          gateway: 172.30.89.1

x-python-service: &python-service
  restart: unless-stopped
  init: true
  stop_grace_period: 10s
  depends_on:
    mosquitto:
      condition: service_healthy

x-bus: &bus
  MQTT_URL: mqtt://mosquitto:1883
  INUS_MODE: ${INUS_MODE:-production}

services:
  mongo:
    image: mongo:7
    restart: unless-stopped
    environment:
      MONGO_INITDB_ROOT_USERNAME: ${INUS_MONGO_USER:?set INUS_MONGO_USER in .env}
      MONGO_INITDB_ROOT_PASSWORD: ${INUS_MONGO_PASSWORD:?set INUS_MONGO_PASSWORD in .env}
    volumes:
      - mongo-data:/data/db
    healthcheck:
      test: ["CMD", "mongosh", "--quiet", "--eval", "db.adminCommand('ping').ok"]
      interval: 10s
      timeout: 5s
      start_period: 20s
      retries: 5

  broker-init:
    build:
      context: .
      dockerfile: deploy/docker/broker-init.Dockerfile
    env_file: .env
    user: "0:0"
    restart: "no"
    command:
      - python
      - -m
      - broker.prepare
      - --out
      - /secrets
      - --chown
      - "1883:1883"
      - --cert-name
      - ${INUS_MQTT_TLS_NAME:-localhost}
      - --cert-name
      - mosquitto
    volumes:
      - broker-secrets:/secrets

  mosquitto:
    image: eclipse-mosquitto:2
    restart: unless-stopped
    depends_on:
      broker-init:
        condition: service_completed_successfully
    ports:
      - "127.0.0.1:${INUS_MQTT_PORT:-1883}:1883"  # plain MQTT on the host's loopback only, for ingest
      - "${INUS_MQTTS_PORT:-8883}:8883"
    volumes:
      - ./broker/mosquitto.conf:/mosquitto/config/mosquitto.conf:ro
      - broker-secrets:/mosquitto/secrets:ro
      - broker-data:/mosquitto/data
    healthcheck:
      test: ["CMD", "mosquitto_sub", "-h", "127.0.0.1", "-p", "1880", "-t", "$$SYS/broker/uptime", "-C", "1", "-W", "5"]
      interval: 10s
      timeout: 8s
      start_period: 10s
      retries: 5

  # Host networking: aiortc's ICE candidates are the host's own addresses, so the browsers' media (UDP) reaches
  # ingest without a relay, and assets' UDP telemetry and video arrive on the host's ports; the broker is the
  # loopback port above, and WHEP listens on the project network's gateway only.
  ingest:
    <<: *python-service
    build:
      context: .
      dockerfile: deploy/docker/ingest.Dockerfile
    command: ["python", "-m", "services.ingest"]
    network_mode: host
    environment:
      <<: *bus
      MQTT_URL: mqtt://127.0.0.1:${INUS_MQTT_PORT:-1883}
      INUS_MQTT_USERNAME: ingest
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_INGEST:?set INUS_BROKER_PASSWORD_INGEST in .env}
      INUS_INGEST_WHEP_HOST: 172.30.89.1
      INUS_INGEST_WHEP_PORT: "8889"
      INUS_INGEST_WHEP_PUBLIC_URL: http://172.30.89.1:8889
      INUS_INGEST_WHEP_TOKEN: ${INUS_WHEP_TOKEN:?set INUS_WHEP_TOKEN in .env}
      INUS_INGEST_ASSETS_FILE: /etc/inus/assets.yaml
      INUS_INGEST_RECORDINGS_DIR: /data/recordings
    volumes:
      - ${INUS_INGEST_ASSETS:-./services/ingest/assets.example.yaml}:/etc/inus/assets.yaml:ro
      - recordings:/data/recordings  # the cameras' segments (docs/recording.md); the back end fetches them over WHEP's port

  detection:
    <<: *python-service
    build:
      context: .
      dockerfile: deploy/docker/detection.Dockerfile
    command: ["python", "-m", "services.detection"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: detection
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_DETECTION:?set INUS_BROKER_PASSWORD_DETECTION in .env}

  tracking:
    <<: *python-service
    build:
      context: .
      dockerfile: deploy/docker/tracking.Dockerfile
    command: ["python", "-m", "services.tracking"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: tracking
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_TRACKING:?set INUS_BROKER_PASSWORD_TRACKING in .env}

  localization:
    <<: *python-service
    build:
      context: .
      dockerfile: deploy/docker/localization.Dockerfile
    command: ["python", "-m", "services.localization"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: localization
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_LOCALIZATION:?set INUS_BROKER_PASSWORD_LOCALIZATION in .env}
      INUS_LOCALIZATION_DETECTIONS_FROM: tracked

  usv_fusion:
    <<: *python-service
    build:
      context: .
      dockerfile: deploy/docker/usv_fusion.Dockerfile
    command: ["python", "-m", "services.usv_fusion"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: usv_fusion
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_USV_FUSION:?set INUS_BROKER_PASSWORD_USV_FUSION in .env}

  backend:
    <<: *python-service
    build:
      context: .
      dockerfile: deploy/docker/backend.Dockerfile
    command: ["python", "-m", "services.backend"]
    depends_on:
      mosquitto:
        condition: service_healthy
      mongo:
        condition: service_healthy
    ports:
      - "${INUS_HTTP_PORT:-8080}:8080"
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: backend
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_BACKEND:?set INUS_BROKER_PASSWORD_BACKEND in .env}
      MONGO_URI: mongodb://${INUS_MONGO_USER:?set INUS_MONGO_USER in .env}:${INUS_MONGO_PASSWORD:?set INUS_MONGO_PASSWORD in .env}@mongo:27017/?authSource=admin
      INUS_BACKEND_HOST: 0.0.0.0
      INUS_BACKEND_PORT: "8080"
      INUS_BACKEND_ADMIN_PASSWORD: ${INUS_BACKEND_ADMIN_PASSWORD:?set INUS_BACKEND_ADMIN_PASSWORD in .env}
      INUS_BACKEND_WHEP_UPSTREAM_TOKEN: ${INUS_WHEP_TOKEN:?set INUS_WHEP_TOKEN in .env}
      INUS_BACKEND_INGEST_ORIGINS: '["http://172.30.89.1:8889"]'
      INUS_BACKEND_BASEMAP_DIRS: '["/data/basemaps"]'
    volumes:
      - ./basemaps:/data/basemaps:ro  # offline base layers: drop MBTiles, PMTiles and GeoTIFF files here

  events:
    <<: *python-service
    profiles: ["tak"]
    build:
      context: .
      dockerfile: deploy/docker/events.Dockerfile
    command: ["python", "-m", "services.events"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: events
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_EVENTS:?set INUS_BROKER_PASSWORD_EVENTS in .env}
      INUS_EVENTS_TAK_URL: ${INUS_EVENTS_TAK_URL:-udp://239.2.3.1:6969}
      INUS_EVENTS_VIDEO_BASE_URL: ${INUS_EVENTS_VIDEO_BASE_URL:-}

  sim-uav1:
    <<: *python-service
    profiles: ["sim"]
    build:
      context: .
      dockerfile: deploy/docker/sim.Dockerfile
    command: ["python", "-m", "services.sim", "world", "--asset", "uav1"]
    healthcheck:
      test: ["CMD", "python", "-m", "services.stack.probe", "sim-world", "--instance", "uav1"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: sim
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_SIM:?set INUS_BROKER_PASSWORD_SIM in .env}
      INUS_SIM_WORLD_OUTPUT: stream
      INUS_SIM_WORLD_EPOCH: "2026-01-01T00:00:00Z"
      INUS_SIM_WORLD_VIDEO_UDP: 172.30.89.1:5600
      INUS_SIM_WORLD_MAVLINK_UDP: 172.30.89.1:14550

  sim-mast1:
    <<: *python-service
    profiles: ["sim"]
    build:
      context: .
      dockerfile: deploy/docker/sim.Dockerfile
    command: ["python", "-m", "services.sim", "world", "--asset", "mast1"]
    healthcheck:
      test: ["CMD", "python", "-m", "services.stack.probe", "sim-world", "--instance", "mast1"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: sim
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_SIM:?set INUS_BROKER_PASSWORD_SIM in .env}
      INUS_SIM_WORLD_OUTPUT: stream
      INUS_SIM_WORLD_EPOCH: "2026-01-01T00:00:00Z"
      INUS_SIM_WORLD_VIDEO_UDP: 172.30.89.1:5602

  sim-harbour:
    <<: *python-service
    profiles: ["sim"]
    build:
      context: .
      dockerfile: deploy/docker/sim.Dockerfile
    command: ["python", "-m", "services.sim", "harbour"]
    healthcheck:
      test: ["CMD", "python", "-m", "services.stack.probe", "--asset", "usv_a"]
    environment:
      <<: *bus
      INUS_MQTT_USERNAME: sim
      INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_SIM:?set INUS_BROKER_PASSWORD_SIM in .env}

volumes:
  mongo-data:
  broker-data:
  recordings:
  broker-secrets:

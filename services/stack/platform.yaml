# The platform's services, once: their broker accounts, ports, origins and the settings each needs, for the three
# ways INUS runs: the local stack (`python -m services.stack`, `make demo`), docker-compose.yml and deploy/k8s.
# Loaded by services/stack/platform.py; tests/unit/deploy/test_platform.py renders all three deployments and
# fails on any difference from this file. Change a service's wiring here first, then in each deployment.
#
# A setting's value is one of:
#   secret: NAME        the value of secret NAME: `${VARIABLE:?}` from .env in Compose, key VARIABLE of Secret
#                       inus-env in Kubernetes; in the stack only when the secret says `stack: generated` (one
#                       random value per run, given to every setting that names it)
#   value: TEXT         a literal, the same in Compose and Kubernetes
#   stack/compose/k8s:  a literal for that deployment only ({secret.NAME} in it: a secret's value; {group}: the
#                       ingest asset group of the Kubernetes workload; {field:PATH}: the pod's own field; in the
#                       stack {run_dir}, {repo} and {ingest_whep_port}: its run folder, the repository, ingest's
#                       WHEP port as INUS_INGEST_WHEP_PORT sets it)
# A setting missing from a deployment where its service runs says why.
# Every Python service also gets, in Compose and Kubernetes: MQTT_URL (the broker below), INUS_MODE=production,
# INUS_MQTT_USERNAME (its account) and INUS_MQTT_PASSWORD (secret broker-<account>); the stack gives every child
# MQTT_URL and MONGO_URI of the servers it starts and runs them in development mode on its anonymous broker.
version: 1

secrets:
  whep-token:
    variable: INUS_WHEP_TOKEN
    stack: generated
    title: Bearer token of ingest's WHEP server; the back end's WHEP proxy sends it upstream
  admin-password:
    variable: INUS_BACKEND_ADMIN_PASSWORD
    title: The back end's first admin (the stack leaves it unset, so the back end prints a generated one)
  mongo-user:
    variable: INUS_MONGO_USER
    title: MongoDB root user
  mongo-password:
    variable: INUS_MONGO_PASSWORD
    title: MongoDB root password

# Broker users per role (broker/accounts.py, .env.example); each one's password is secret broker-<user>, variable
# INUS_BROKER_PASSWORD_<USER>. The stack's broker gives the readonly users (external consumers) a listener with
# their accounts and ACL (broker/mosquitto.consumers.conf); their password is that variable's, else generated.
accounts:
  service: [ingest, detection, tracking, localization, usv_fusion, sim]
  backend: [backend]
  asset: []
  readonly: [consumer]
  bridge: [events]

# How a service reaches the broker in each deployment (compose_host: from a container on the host's network).
broker:
  compose: mqtt://mosquitto:1883
  compose_host: mqtt://127.0.0.1:1883
  k8s: mqtt://broker:1883

# The address on the Compose network's host side (its gateway): host-networked ingest binds its WHEP server there,
# so the back end reaches it and nothing outside the host does.
compose_gateway: 172.30.89.1

servers:
  broker:
    names: {compose: mosquitto, k8s: broker}
    ports:
      mqtt: {port: 1883, publish: {compose: loopback}, title: "plain MQTT, on the host loopback for host-networked ingest"}
      mqtts: {port: 8883, publish: {compose: all}, title: MQTT over TLS for assets outside}
  mongo:
    names: {compose: mongo, k8s: mongo}
    ports:
      mongodb: {port: 27017, title: "the system of record, for the back end only"}

services:
  backend:
    account: backend
    ports:
      http: {port: 8080, publish: {compose: all, k8s: all}, origin: true, title: "REST, SSE, the workstation and /whep/{asset}/{camera}"}
    settings:
      MONGO_URI:
        why: "the stack gives every child the URI of the database it starts"
        compose: "mongodb://{secret.mongo-user}:{secret.mongo-password}@mongo:27017/?authSource=admin"
        k8s: "mongodb://{secret.mongo-user}:{secret.mongo-password}@mongo-0.mongo:27017,mongo-1.mongo:27017,mongo-2.mongo:27017/?replicaSet=rs0&authSource=admin"
      INUS_MONGO_USER: {secret: mongo-user, in: [k8s], why: "part of MONGO_URI ($(VAR) expansion); Compose interpolates it"}
      INUS_MONGO_PASSWORD: {secret: mongo-password, in: [k8s], why: "part of MONGO_URI ($(VAR) expansion)"}
      MONGO_HOSTS: {k8s: "mongo-0.mongo:27017,mongo-1.mongo:27017,mongo-2.mongo:27017", why: "part of MONGO_URI, from ConfigMap inus-platform"}
      MONGO_REPLICA_SET: {k8s: rs0, why: "part of MONGO_URI, from ConfigMap inus-platform"}
      INUS_BACKEND_HOST: {value: 0.0.0.0, why: "the stack listens on loopback (the default)"}
      INUS_BACKEND_PORT: {value: "8080", why: "the stack uses the default, the port above"}
      INUS_BACKEND_ADMIN_PASSWORD: {secret: admin-password, why: "unset in the stack: the back end prints a generated one"}
      INUS_BACKEND_WHEP_UPSTREAM_TOKEN: {secret: whep-token}
      INUS_BACKEND_INGEST_ORIGINS:
        stack: '["http://127.0.0.1:{ingest_whep_port}"]'
        compose: '["http://172.30.89.1:8889"]'
        k8s: '["http://ingest-air:8889", "http://ingest-mast:8889"]'
        why: "where ingest's WHEP and recordings are served (its INUS_INGEST_WHEP_PUBLIC_URL), the only servers the back end calls"
      INUS_BACKEND_BASEMAP_DIRS:
        stack: '["{repo}/basemaps", "{run_dir}/sim/basemaps"]'
        compose: '["/data/basemaps"]'
        k8s: '["/data/basemaps"]'
      INUS_BACKEND_INSTANCE: {k8s: "{field:metadata.name}", why: "two replicas; Compose and the stack run one"}
      INUS_BACKEND_LIFECYCLE_PARTITIONS: {k8s: "4", why: "the two replicas share four lifecycle partitions (docs/scaling.md); one back end needs none"}
      INUS_BACKEND_TRUST_FORWARDED_FOR: {k8s: "true", why: "behind the cluster's load balancer"}
      INUS_MQTT_SESSION_EXPIRY_S: {k8s: "300", why: "a restarted replica resumes its session (default elsewhere)"}

  ingest:
    account: ingest
    workloads: {k8s: [ingest-air, ingest-mast]}
    network: {compose: host}
    ports:
      whep: {port: 8889, title: "WHEP signalling; only the back end's proxy calls it, never published"}
      mavlink: {port: 14550, protocol: UDP, site: true, title: "telemetry from an asset file's UAVs (where one listens); the demo's uav1"}
      demo-uav1-video: {port: 5600, protocol: UDP, site: true, title: "the demo's uav1: H.264 + KLV in MPEG-TS (assets.demo.yaml)"}
      demo-mast1-video: {port: 5602, protocol: UDP, site: true, title: "the demo's mast1: thermal H.264 + KLV in MPEG-TS (assets.demo.yaml)"}
    settings:
      INUS_INGEST_WHEP_HOST: {compose: 172.30.89.1, k8s: 0.0.0.0, why: "the stack binds loopback (the default)"}
      INUS_INGEST_WHEP_PORT: {value: "8889", why: "the stack uses the default, the port above"}
      INUS_INGEST_WHEP_PUBLIC_URL:
        compose: "http://172.30.89.1:8889"
        k8s: "http://ingest-{group}:8889"
        why: "in the stack the bound address (the default) is where the back end calls"
      INUS_INGEST_WHEP_TOKEN: {secret: whep-token}
      INUS_INGEST_ASSETS_FILE:
        stack: services/ingest/assets.demo.yaml
        compose: /etc/inus/assets.yaml
        k8s: "/etc/inus/assets/{group}.yaml"
      INUS_INGEST_INSTANCE: {k8s: "{group}", why: "one ingest per asset group; Compose and the stack run one"}
      INUS_INGEST_RECORDINGS_DIR:
        stack: "{run_dir}/recordings"
        compose: /data/recordings
        k8s: /data/recordings

  detection:
    account: detection
    settings:
      INUS_DETECTION_INSTANCE: {k8s: "{field:metadata.name}", why: "autoscaled workers; Compose runs one"}
      INUS_MQTT_SESSION_EXPIRY_S: {k8s: "0", why: "workers with throw-away names leave the share group at once"}
      INUS_DETECTION_SHARE_GROUP: {k8s: detection, why: "the default group, named where workers scale out"}
      INUS_DETECTION_THREADS: {k8s: "1", why: "one inference thread per one-CPU pod"}
      OMP_NUM_THREADS: {k8s: "1", why: "one inference thread per one-CPU pod"}
      INUS_DETECTION_MODELS_DIR: {k8s: /opt/inus/models, why: "models on volume inus-models; the images carry theirs"}

  tracking:
    account: tracking
    settings:
      INUS_TRACKING_INSTANCE: {k8s: "{field:metadata.name}", why: "hash partitions; Compose runs one"}
      INUS_TRACKING_PARTITIONS: {k8s: "2", why: "one partition per StatefulSet replica"}
      INUS_TRACKING_PARTITION: {k8s: "{field:metadata.labels['apps.kubernetes.io/pod-index']}", why: "the replica's ordinal"}

  localization:
    account: localization
    settings:
      INUS_LOCALIZATION_DETECTIONS_FROM: {value: tracked, stack: tracked}
      INUS_LOCALIZATION_GROUND:
        stack: '{"kind": "grid", "path": "{run_dir}/sim/dem.npz"}'
        why: "the simulated world's terrain; a site sets its own ground model"
      INUS_LOCALIZATION_CAMERAS:
        stack: '{"uav1/rgb": {"calibration_file": "{run_dir}/sim/uav1-rgb.json"}, "mast1/thermal": {"calibration_file": "{run_dir}/sim/mast1-thermal.json"}}'
        why: "the simulated cameras' calibrations; Kubernetes reads a calibration folder"
      INUS_LOCALIZATION_INSTANCE: {k8s: "{field:metadata.name}", why: "scaled workers; Compose runs one"}
      INUS_MQTT_SESSION_EXPIRY_S: {k8s: "0", why: "workers with throw-away names leave the share group at once"}
      INUS_LOCALIZATION_SHARE_GROUP: {k8s: localization, why: "the default group, named where workers scale out"}
      INUS_LOCALIZATION_CALIBRATIONS_DIR: {k8s: /etc/inus/calibration, why: "ConfigMap inus-calibration"}

  usv_fusion:
    account: usv_fusion
    workloads: {k8s: [usv-fusion]}
    settings:
      INUS_USV_FUSION_INSTANCE: {k8s: harbour, why: "one Deployment per USV group"}
      INUS_USV_FUSION_GROUPS: {k8s: '{"harbour": ["usv_a", "usv_b"]}', why: "the site's USV pairs (the default is the demo's)"}
      INUS_USV_FUSION_MODEL_PATH: {k8s: /opt/inus/models/usv_fusion/mgnn_danet.onnx, why: "model on volume inus-models"}
      INUS_USV_FUSION_THREADS: {k8s: "1", why: "one thread per pod"}
      OMP_NUM_THREADS: {k8s: "1", why: "one thread per pod"}

  events:
    account: events
    optional: {stack: "only with a TAK endpoint (INUS_STACK_TAK_URL)", compose: "profile tak"}
    settings:
      INUS_EVENTS_TAK_URL: {stack: "{tak_url}", compose: "udp://239.2.3.1:6969", k8s: "tcp://tak.example.org:8087"}
      INUS_EVENTS_VIDEO_BASE_URL: {compose: "", k8s: "", why: "the stack's TAK users are on this host"}
      INUS_EVENTS_MIN_INTERVAL_S: {k8s: "1", why: "a shared TAK server; one host sends at the default rate"}

  # The simulated UAV and mast are real sources: video as H.264 in MPEG-TS over UDP with ST 0601 KLV, the UAV's
  # telemetry as MAVLink over UDP, to ingest's demo ports above (services/ingest/assets.demo.yaml); ingest
  # publishes their frames, telemetry and status. In Compose they send to host-networked ingest on the gateway.
  # In the stack {udp:NAME} is this run's number of ingest's port NAME: the described one unless it is taken
  # (another stack on the host), when the stack moves it and gives ingest its asset file with the port moved.
  sim-uav1:
    account: sim
    module: services.sim
    in: [stack, compose]
    optional: {compose: "profile sim"}
    settings:
      INUS_SIM_WORLD_OUTPUT: {value: stream, stack: stream}
      INUS_SIM_WORLD_EPOCH:
        value: "2026-01-01T00:00:00Z"
        stack: "2026-01-01T00:00:00Z"
        why: "one world clock: every simulated camera shows an actor in one place at one time"
      INUS_SIM_WORLD_VIDEO_UDP: {stack: "127.0.0.1:{udp:demo-uav1-video}", compose: "172.30.89.1:5600"}
      INUS_SIM_WORLD_MAVLINK_UDP: {stack: "127.0.0.1:{udp:mavlink}", compose: "172.30.89.1:14550"}
  sim-mast1:
    account: sim
    module: services.sim
    in: [stack, compose]
    optional: {compose: "profile sim"}
    settings:
      INUS_SIM_WORLD_OUTPUT: {value: stream, stack: stream}
      INUS_SIM_WORLD_EPOCH:
        value: "2026-01-01T00:00:00Z"
        stack: "2026-01-01T00:00:00Z"
        why: "one world clock: every simulated camera shows an actor in one place at one time"
      INUS_SIM_WORLD_VIDEO_UDP: {stack: "127.0.0.1:{udp:demo-mast1-video}", compose: "172.30.89.1:5602"}
  sim-harbour:
    account: sim
    module: services.sim
    in: [stack, compose]
    optional: {compose: "profile sim"}

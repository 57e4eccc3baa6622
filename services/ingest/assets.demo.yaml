# INUS ingest for `make demo`: the simulator's assets (services/sim) publish frames, telemetry, status and
# acks themselves; ingest serves their live video over WHEP. Names are the simulator's presets.
version: 1
assets:
  - name: uav1
    kind: uav
    cameras:
      - name: rgb
        source: {kind: sim}
  - name: mast1
    kind: fixed_camera
    cameras:
      - name: thermal
        modality: thermal
        source: {kind: sim}

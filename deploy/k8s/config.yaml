# Configuration every pod reads: the platform's addresses, the ingest asset files (one per asset group) and the
# camera calibration files (shared.geometry's inus-camera-calibration JSON). Replace the examples with yours.
apiVersion: v1
kind: ConfigMap
metadata:
  name: inus-platform
  labels:
    app.kubernetes.io/name: inus-platform
data:
  # The EMQX cluster's plain listener (Service broker in emqx.yaml); assets outside the cluster use 8883 (TLS).
  MQTT_URL: mqtt://broker:1883
  # Seeds of the MongoDB replica set (mongo.yaml); the back end adds the credentials from Secret inus-env.
  MONGO_HOSTS: mongo-0.mongo:27017,mongo-1.mongo:27017,mongo-2.mongo:27017
  MONGO_REPLICA_SET: rs0
  # The TAK server's CoT input for the Cursor-on-Target bridge (events.yaml): tcp://host:port or udp://host:port.
  TAK_URL: tcp://tak.example.org:8087
---
# Ingest asset files (schema: services/ingest/assets.py, docs/ingest.md), one key per asset group: each
# ingest Deployment in ingest.yaml serves one group. Relative paths resolve against /etc/inus/assets, where the
# calibration files below appear under calibration/.
apiVersion: v1
kind: ConfigMap
metadata:
  name: inus-assets
  labels:
    app.kubernetes.io/name: inus-assets
data:
  air.yaml: |
    version: 1
    assets:
      - name: uav1
        kind: uav
        telemetry: {kind: mavlink_udp, host: 0.0.0.0, port: 14550}
        autopilot: {host: 192.0.2.10, port: 14555, system_id: 1, component_id: 1}
        ground: {height_m: 270.0, geoid_undulation_m: 35.0}
        cameras:
          - name: rgb
            source: {kind: stream, url: "rtsp://192.0.2.10:8554/video", read_timeout_s: 5}
            hfov_deg: 72.0
            analysis_rate_hz: 5
            jpeg_quality: 85
            zoom: {mode: digital, max_zoom: 8}
            gimbal: {mode: pitchyaw, pitch_min_deg: -90, pitch_max_deg: 20}
            live: {codec: h264, fps: 30, bitrate_kbps: 2500}
  mast.yaml: |
    version: 1
    assets:
      - name: mast1
        kind: fixed_camera
        telemetry:
          kind: fixed
          position: {lat: 38.1012, lon: 23.7791, alt_m: 282.0, alt_ref: ellipsoid}
          platform: {yaw_deg: 45.0, pitch_deg: 0.0, roll_deg: 0.0}
          gimbal: {yaw_deg: 0.0, pitch_deg: -12.0, roll_deg: 0.0}
        cameras:
          - name: thermal
            modality: thermal
            source: {kind: stream, url: "rtsp://192.0.2.20:554/thermal", read_timeout_s: 5}
            calibration: calibration/mast1-thermal.json
            analysis_rate_hz: 5
            stall_timeout_s: 10
            retry_max_s: 60
---
# Calibration files by name; ingest reads them through its asset files, localization from calibrations_dir.
apiVersion: v1
kind: ConfigMap
metadata:
  name: inus-calibration
  labels:
    app.kubernetes.io/name: inus-calibration
data:
  mast1-thermal.json: |
    {
      "format": "inus-camera-calibration",
      "version": 1,
      "model": "brown_conrady_opencv",
      "camera": "mast1/thermal",
      "width": 640,
      "height": 512,
      "fx": 1116.0,
      "fy": 1116.0,
      "cx": 319.5,
      "cy": 255.5,
      "k1": -0.12,
      "k2": 0.03,
      "k3": 0.0,
      "p1": 0.0,
      "p2": 0.0
    }

# INUS ingest: the assets this instance serves (schema: services/ingest/assets.py, docs/ingest.md).
# Relative paths are relative to this file. Names are topic levels: [A-Za-z0-9_-], at most 64 characters.
version: 1
assets:
  # A real UAV: H.264 over RTSP, MAVLink telemetry on UDP 14550, commands back to its autopilot.
  - name: uav1
    kind: uav
    telemetry: {kind: mavlink_udp, host: 0.0.0.0, port: 14550}
    autopilot: {host: 127.0.0.1, port: 14555, system_id: 1, component_id: 1}  # the vehicle's address
    ground: {height_m: 270.0, geoid_undulation_m: 35.0}  # ellipsoid heights near Tatoi
    cameras:
      - name: rgb
        source: {kind: stream, url: "rtsp://127.0.0.1:8554/video", read_timeout_s: 5}  # the vehicle's stream
        hfov_deg: 72.0                 # or calibration: calib/uav1-rgb.json (shared.geometry format)
        analysis_rate_hz: 5
        jpeg_quality: 85
        zoom: {mode: digital, max_zoom: 8}
        gimbal: {mode: pitchyaw, pitch_min_deg: -90, pitch_max_deg: 20}
        live: {codec: h264, fps: 30, bitrate_kbps: 2500}

  # A thermal camera on a mast: a fixed pose, frames from a folder of images (a recorded sequence).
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
        source: {kind: images, folder: recordings/mast1, pattern: "*.png", fps: 10, loop: true}
        hfov_deg: 32.0
        analysis_rate_hz: 5
        stall_timeout_s: 10
        retry_max_s: 60

  # The simulator's assets: they publish frames, telemetry, status and acks themselves; ingest serves their
  # live video. The names must be the simulator's.
  - name: sim_uav
    kind: uav
    cameras:
      - name: rgb
        source: {kind: sim}
  - name: sim_mast
    kind: fixed_camera
    cameras:
      - name: thermal
        modality: thermal
        source: {kind: sim}

# Other sources, for reference:
#   source: {kind: file, path: flights/f1.mp4, loop: true, start_time: "2024-05-01T10:00:00Z"}
#   source: {kind: device, device: /dev/video0, width: 1280, height: 720, fps: 30}
#   source: {kind: stream, url: "http://127.0.0.1:8081/mjpg/video.mjpg"}
#   telemetry: {kind: tlog, path: flights/f1.tlog}
#   telemetry: {kind: klv_file, path: flights/f1.ts}            # raw KLV or MPEG-TS with a KLV stream
#   telemetry: {kind: klv_udp, port: 15000, container: mpegts}
#   telemetry: {kind: srt, path: flights/DJI_0001.SRT, utc_offset_h: 3}
#   telemetry: {kind: mqtt}                                     # the asset publishes Telemetry JSON itself

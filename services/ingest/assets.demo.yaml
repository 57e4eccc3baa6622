# INUS ingest for `make demo`: the simulator's assets (services/sim, output stream) are sources like real ones.
# uav1 streams H.264 with MISB ST 0601 KLV in MPEG-TS over UDP and sends its telemetry as MAVLink over UDP (a
# STANAG 4609 drone); mast1 streams thermal H.264 in MPEG-TS over UDP, its pose in the stream's KLV. Ingest decodes,
# aligns and publishes their frames, telemetry and status, and relays their H.264 to the workstation as it is.
# The simulator still answers zoom and point commands itself (commands: asset). Ports: services/stack/platform.yaml;
# every interface, as Compose's simulated assets send from their network to host-networked ingest.
# Both cameras are recorded (H.264 remuxed with its KLV, `recording:` defaults) into INUS_INGEST_RECORDINGS_DIR, which
# the stack sets to its run folder's recordings/ (docs/recording.md).
version: 1
assets:
  - name: uav1
    kind: uav
    commands: asset
    # heights: the simulated world's ground at the take-off point and its geoid (services/sim/world/config.py);
    # ingest publishes ellipsoidal heights from them, so the map's footprints and localization agree
    ground: {height_m: 270.0, geoid_undulation_m: 35.0}
    telemetry: {kind: mavlink_udp, host: 0.0.0.0, port: 14550}
    cameras:
      - name: rgb
        source: {kind: mpegts_udp, host: 0.0.0.0, port: 5600}
        retry_max_s: 2.0  # the simulator may start streaming after ingest listens: look again soon
  - name: mast1
    kind: fixed_camera
    commands: asset
    ground: {height_m: 267.8, geoid_undulation_m: 35.0}  # the ground at the mast's foot
    telemetry: {kind: stream_klv}
    # a frame's KLV packet leaves with the next frame (shared/media/mpegts.py): a frame takes the pose of the one
    # before, moved on to its time, at once; the mast stands still, so that is its pose even at a slow frame rate
    pose_wait_s: 0.0
    pose_max_extrapolation_s: 3.0
    cameras:
      - name: thermal
        modality: thermal
        source: {kind: mpegts_udp, host: 0.0.0.0, port: 5602}
        retry_max_s: 2.0

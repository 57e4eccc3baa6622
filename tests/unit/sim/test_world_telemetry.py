"""Telemetry: truth without noise, errors of the size asked for, delay, and bytes that parse back."""

from __future__ import annotations

import numpy as np

from services.sim.world.export import DAY_EPOCH
from services.sim.world.simcam import SimulatedCamera
from services.sim.world.telemetry import TelemetryNoise, TelemetryStream, as_msl, to_contract
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ned
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import TlogWriter
from shared.protocols.st0601 import encode_local_set


def test_without_noise_the_report_is_the_truth(uav_cam: SimulatedCamera) -> None:
    s = uav_cam.telemetry.sample(37)
    st = s.truth
    assert (s.reported.lat, s.reported.lon, s.reported.h) == (st.lat, st.lon, st.h)
    assert s.reported.platform.yaw_deg == st.attitude.yaw_deg and s.t_stamp == s.t_true == 3.7


def test_noise_sizes_and_delay(uav_cam: SimulatedCamera) -> None:
    noise = TelemetryNoise(gnss_sigma_m=2.0, attitude_sigma_deg=0.5, delay_s=0.2, jitter_s=0.02)
    stream = TelemetryStream(uav_cam.rig, noise, seed=5)
    errs, att, lag = [], [], []
    for k in range(0, 400, 4):
        s = stream.sample(k)
        st = s.truth
        ned = geodetic_to_ned(s.reported.lat, s.reported.lon, s.reported.h, LocalOrigin(st.lat, st.lon, st.h))[0]
        errs.append(np.hypot(ned[0], ned[1]))
        att.append(s.reported.platform.pitch_deg - st.attitude.pitch_deg)
        lag.append(s.t_stamp - s.t_true)
    assert 1.5 < np.sqrt(np.mean(np.square(errs)) / 2) < 2.5
    assert 0.35 < np.std(att) < 0.65
    assert np.all(np.abs(np.array(lag) - 0.2) <= 0.02 + 1e-12) and np.std(lag) > 0.005
    again = TelemetryStream(uav_cam.rig, noise, seed=5).sample(40)
    assert again == stream.sample(40)


def test_mavlink_and_klv_bytes_decode_to_the_reported_pose(uav_cam: SimulatedCamera, tmp_path) -> None:
    samples = [uav_cam.telemetry.sample(k) for k in range(20)]
    reported = [as_msl(to_contract(s, "uav1", DAY_EPOCH), 35.0) for s in samples]
    enc = MavlinkEncoder(system_id=1)
    path = tmp_path / "t.tlog"
    with path.open("wb") as f:
        tlog = TlogWriter(f)
        for s, m in zip(samples, reported, strict=True):
            us = int((DAY_EPOCH.timestamp() + s.t_stamp) * 1e6)
            boot = round((s.t_stamp + 60) * 1000)
            tlog.write(enc.system_time(boot, time_unix_us=us), us)
            for frame in enc.telemetry_frames(m, boot, home_alt_msl_m=m.home_alt_m):
                tlog.write(frame, us)
    decoded = MavlinkTelemetryDecoder("uav1").feed_tlog(path.read_bytes())
    assert len(decoded) >= 15
    last = decoded[-1]
    assert abs(last.position.lat - reported[-1].position.lat) < 1e-6
    assert abs(last.position.alt_m - reported[-1].position.alt_m) < 0.01
    assert reported[-1].home_alt_m is not None
    klv = b"".join(encode_local_set(telemetry_to_local_set(m)) for m in reported)
    sets = KlvStreamReader().feed(klv)
    assert len(sets) == len(reported)
    lat = sets[-1][1].sensor_lat_deg
    assert lat is not None and abs(lat - reported[-1].position.lat) < 1e-6

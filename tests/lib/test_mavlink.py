"""mcsensors.mavlink: DataFlash and tlog reading, live recording against a simulated vehicle on 127.0.0.1."""

import socket
import threading
import time

import numpy as np
import pytest

from mcsensors import datasets
from mcsensors import mavlink
from mcsensors.constants import G0

LOG = ("imu", "ardupilot_pixhawk_dataflash", "log171.bin")


def _free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Vehicle:
    """simulate_vehicle in a thread; always joined (it stops by itself after `duration`)."""

    def __init__(self, duration=4.0, **kw):
        self.port = _free_udp_port()
        self.requests = []
        self.thread = threading.Thread(target=mavlink.simulate_vehicle, args=(self.port,),
                                       kwargs=dict(duration=duration, requests=self.requests,
                                                   rng=np.random.default_rng(self.port), **kw), daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.thread.join(timeout=10)
        assert not self.thread.is_alive(), "the simulated vehicle did not stop by itself"


# ---- DataFlash ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def dataflash():
    return mavlink.read_dataflash(datasets.path(*LOG), types=["IMU", "IMU2", "IMU3", "BARO", "MAG"])


def test_dataflash_arrays_units_and_parameters(dataflash):
    for name in ("IMU", "IMU2", "IMU3"):
        m = dataflash[name]
        assert len(m["t"]) == 11916
        assert np.median(np.diff(m["t"])) == pytest.approx(0.02)           # 50 Hz, in seconds
        acc = dataflash.vector(name, "Acc")
        rest = (m["t"] > 30) & (m["t"] < 70)
        # at rest, m/s² and FRD: |a| near g, z about -g
        assert 9.0 < np.linalg.norm(acc[rest], axis=1).mean() < 10.0
        assert acc[rest, 2].mean() < -9.0
    assert len(dataflash.params) == 491
    assert dataflash.params["INS_ACC2OFFS_Z"] == pytest.approx(1.2784321)
    assert 90_000 < dataflash["BARO"]["Press"].mean() < 100_000           # Pa
    assert set(dataflash.messages) == {"IMU", "IMU2", "IMU3", "BARO", "MAG"}


def test_old_spellings_warn(tmp_path):
    with pytest.warns(DeprecationWarning, match=r"^mcsensors: mcsensors\.mavlink\.G_MAVLINK is deprecated.*"
                                                r"use mcsensors\.constants\.G0$"):
        assert mavlink.G_MAVLINK == G0 == 9.80665
    with pytest.warns(DeprecationWarning, match=r"use read_dataflash\(path, types=\['IMU3'\]\)"):
        log = mavlink.read_dataflash(datasets.path(*LOG), ["IMU3"])
    assert set(log.messages) == {"IMU3"}
    with pytest.warns(DeprecationWarning, match=r"use read_tlog\(path, messages=\['RAW_IMU'\]\)"):
        with pytest.raises(FileNotFoundError, match=r"none\.tlog does not exist \(expected a MAVLink \.tlog\)$"):
            mavlink.read_tlog(tmp_path / "none.tlog", ["RAW_IMU"])
    with pytest.raises(AttributeError, match="has no attribute 'G_NOTHING'"):
        mavlink.G_NOTHING  # noqa: B018


def test_dataflash_error_paths(tmp_path, dataflash):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        mavlink.read_dataflash(tmp_path / "none.bin")
    (tmp_path / "x.tlog").write_bytes(b"")
    with pytest.raises(ValueError, match="read_tlog"):
        mavlink.read_dataflash(tmp_path / "x.tlog")
    with pytest.raises(KeyError, match="no GPS"):
        dataflash["GPS"]
    with pytest.raises(KeyError, match="no columns"):
        dataflash.vector("BARO", "Acc")


def test_loader_gives_the_course_arrays():
    log = datasets.load_ardupilot_pixhawk_dataflash()
    assert [im.acc.shape for im in log.imu] == [(11916, 3)] * 3
    t0, t1 = log.t_rest
    for im in log.imu:
        rest = (im.t > t0) & (im.t < t1)
        assert np.linalg.norm(im.acc[rest], axis=1).std() < 0.06             # still
        assert np.abs(im.gyro[rest]).mean() < 0.01                           # rad/s, not deg/s
    assert log.imu[2].temp_c[0] < 26 and log.imu[2].temp_c[-1] > 41         # IMU3 warms
    assert t1 < log.t_armed < log.t_takeoff < 90 < log.t_touchdown < log.imu[0].t[-1]
    flying = (log.imu[0].t > log.t_takeoff + 5) & (log.imu[0].t < log.t_touchdown - 5)
    assert 0.5 < log.imu[0].acc[flying, 2].std() < 2                        # vibration, not the crash
    assert all(m.unit == "mGa" and m.mag.shape[1] == 3 for m in log.mag)
    assert 400 < np.linalg.norm(log.mag[0].mag, axis=1).mean() < 700       # milligauss
    log.imu[0].acc[:] = 0                                                   # a copy: the cache is safe
    assert np.abs(datasets.load_ardupilot_pixhawk_dataflash().imu[0].acc).max() > 9


# ---- live recording and tlog -------------------------------------------------------------------

def test_record_stops_at_count_with_the_right_units(tmp_path):
    with _Vehicle(duration=4.0) as v:
        t = time.monotonic()
        rec = mavlink.record(f"udpin:127.0.0.1:{v.port}", count=150, progress=False, rate_hz=50,
                             tlog=tmp_path / "sim.tlog", heartbeat_timeout=5)
        took = time.monotonic() - t
    assert rec.stopped_by == "count" and sum(rec.counts.values()) == 150
    assert took < 3.5
    hi, sc = rec.imu("HIGHRES_IMU"), rec.imu("SCALED_IMU")
    # the vehicle's accelerometer reads (0.05, -0.02, -g) + 0.02 m/s² noise
    np.testing.assert_allclose(hi.acc.mean(axis=0), [0.05, -0.02, -G0], atol=0.02)
    # mG → m/s² and mrad/s → rad/s: SCALED_IMU agrees with HIGHRES_IMU to its rounding
    n = min(len(hi.t), len(sc.t))
    assert np.abs(sc.acc[:n] - hi.acc[:n]).max() < 0.6 * G0 * 1e-3
    assert np.abs(sc.gyro[:n] - hi.gyro[:n]).max() < 0.6e-3
    assert np.all(np.abs(sc.temp_c - 35) < 1)                                 # c°C → °C
    p = rec["SCALED_PRESSURE"]["pressure"]
    assert np.all(np.abs(p - 101325) < 5)                                     # hPa → Pa
    assert np.all(np.diff(rec["SCALED_IMU"]["t"]) >= 0)
    # the recorder asked for every message by SET_MESSAGE_INTERVAL, at 50 Hz
    asked = {int(r.param1): r.param2 for r in v.requests if r.get_type() == "COMMAND_LONG"}
    assert asked[26] == pytest.approx(20_000) and asked[105] == pytest.approx(20_000)  # SCALED_IMU, HIGHRES_IMU
    # the tlog holds the same messages
    back = mavlink.read_tlog(tmp_path / "sim.tlog")
    assert back.counts == rec.counts and back.stopped_by == "end of file"
    np.testing.assert_allclose(back["HIGHRES_IMU"]["acc"], hi.acc)


def test_record_stops_after_duration_with_gps_and_range():
    with _Vehicle(duration=3.0) as v:
        t = time.monotonic()
        rec = mavlink.record(f"udpin:127.0.0.1:{v.port}", duration=1.0, progress=False)
        took = time.monotonic() - t
    assert rec.stopped_by == "duration"
    assert 0.9 < took < 3.0
    assert 25 < rec.counts["SCALED_IMU"] < 70                                 # ~50 Hz for ~1 s
    assert np.all(rec["GPS_RAW_INT"]["lat"] == pytest.approx(39.98))          # degE7 → deg
    assert np.all(rec["GPS_RAW_INT"]["alt"] == pytest.approx(50.0))           # mm → m
    assert np.all(np.abs(rec["DISTANCE_SENSOR"]["range"] - 1.2) < 0.06)      # cm → m
    assert set(rec.messages) == set(mavlink.STANDARD_MESSAGES)


def test_record_stops_when_the_vehicle_goes_quiet():
    # long enough that the recorder is listening before the vehicle goes quiet, on a loaded machine too
    with _Vehicle(duration=3.0) as v:
        rec = mavlink.record(f"udpin:127.0.0.1:{v.port}", idle_timeout=0.5, progress=False,
                             messages=["SCALED_IMU"])
    assert rec.stopped_by == "timeout" and 10 < rec.counts["SCALED_IMU"] < 240


def test_ctrl_c_stops_cleanly_and_keeps_what_was_recorded():
    from pymavlink.dialects.v20 import ardupilotmega as mav

    class Conn:                      # a connection that delivers 5 messages, then the user presses Ctrl-C
        n = 0

        def recv_match(self, **kw):
            self.n += 1
            if self.n > 5:
                raise KeyboardInterrupt
            return mav.MAVLink_scaled_imu_message(self.n * 20, 0, 0, -1000, 0, 0, 0, 0, 0, 0, 2500)

    msgs, stopped_by, counts = mavlink._collect(Conn(), ["SCALED_IMU"], count=None, duration=None,
                                                progress=True, stop_time=True, source="test")
    assert stopped_by == "interrupt" and counts == {"SCALED_IMU": 5}
    np.testing.assert_allclose(msgs["SCALED_IMU"]["acc"][:, 2], -G0)
    np.testing.assert_allclose(msgs["SCALED_IMU"]["t_boot"], [0.02, 0.04, 0.06, 0.08, 0.1])


def test_no_heartbeat_says_what_to_check():
    port = _free_udp_port()
    with pytest.raises(TimeoutError, match="QGroundControl"):
        mavlink.record(f"udpin:127.0.0.1:{port}", count=1, heartbeat_timeout=0.3, progress=False)


@pytest.mark.parametrize("kw, match", [
    (dict(duration=-1), "duration"), (dict(count=0), "count"), (dict(rate_hz=0), "rate_hz"),
    (dict(messages=["NOT_A_MESSAGE"]), "unknown MAVLink"),
])
def test_record_rejects_bad_arguments(kw, match):
    with pytest.raises(ValueError, match=match):
        mavlink.record("udpin:127.0.0.1:1", progress=False, **kw)


def test_simulated_vehicle_only_talks_to_loopback_and_is_bounded():
    with pytest.raises(ValueError, match="loopback"):
        mavlink.simulate_vehicle(14550, host="192.168.1.1")
    with pytest.raises(ValueError, match="duration"):
        mavlink.simulate_vehicle(14550, duration=1e6, rng=np.random.default_rng(1))
    with pytest.raises(ValueError, match="rng"):
        mavlink.simulate_vehicle(14550, duration=1.0)
    t = time.monotonic()
    sent = mavlink.simulate_vehicle(_free_udp_port(), duration=5.0, max_messages=30, rng=np.random.default_rng(1))
    assert sent >= 30 and time.monotonic() - t < 2


def test_recording_errors_name_what_was_recorded():
    rec = mavlink.MavlinkRecording(messages={"SCALED_IMU": {}}, source="x")
    with pytest.raises(KeyError, match="SCALED_IMU"):
        rec["HIGHRES_IMU"]
    with pytest.raises(ValueError, match="not an IMU message"):
        rec.imu("GPS_RAW_INT")


def test_tlog_error_paths(tmp_path):
    with pytest.raises(FileNotFoundError):
        mavlink.read_tlog(tmp_path / "none.tlog")
    (tmp_path / "a.bin").write_bytes(b"")
    with pytest.raises(ValueError, match="read_dataflash"):
        mavlink.read_tlog(tmp_path / "a.bin")
    (tmp_path / "empty.tlog").write_bytes(b"")
    with pytest.raises(ValueError, match="none of the messages"):
        mavlink.read_tlog(tmp_path / "empty.tlog")


def test_other_messages_keep_their_numeric_fields():
    rows = [{"mavpackettype": "HEARTBEAT", "type": 2, "autopilot": 3, "custom_mode": 0},
            {"mavpackettype": "HEARTBEAT", "type": 2, "autopilot": 12, "custom_mode": 4}]
    out = mavlink._convert("HEARTBEAT", rows, [0.0, 1.0])
    assert set(out) == {"t", "type", "autopilot", "custom_mode"}
    np.testing.assert_array_equal(out["autopilot"], [3, 12])


@pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs a pseudo-terminal (POSIX)")
def test_record_from_a_serial_port():
    """The serial path (pyserial), on a pseudo-terminal: the vehicle writes MAVLink 2 bytes into its other end."""
    import os
    import tty

    mavutil = mavlink._mavutil()
    master, slave = os.openpty()
    tty.setraw(slave)
    device = os.ttyname(slave)

    def vehicle():                                   # 3 s at 50 Hz, or until the port closes
        with os.fdopen(master, "wb", buffering=0) as f:
            mav = mavutil.mavlink.MAVLink(f, srcSystem=7, srcComponent=1)
            t0 = time.monotonic()
            k = 0
            try:
                while time.monotonic() - t0 < 3.0:
                    if k % 50 == 0:
                        mav.heartbeat_send(2, 3, 0, 0, 3)
                    mav.scaled_imu_send(20 * k, 10, -20, -1000, 1, 2, 3, 300, 0, 450, 3150)
                    k += 1
                    time.sleep(0.02)
            except OSError:                          # the other end was closed: the test is over
                pass

    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    try:
        rec = mavlink.record(device, baud=57600, count=30, messages=["SCALED_IMU"], progress=False)
    finally:
        os.close(slave)
        th.join(timeout=10)
    assert not th.is_alive()
    assert rec.stopped_by == "count" and rec.counts == {"SCALED_IMU": 30} and rec.sysid == 7
    imu = rec.imu()
    np.testing.assert_allclose(imu.acc[0], np.array([10, -20, -1000]) * G0 * 1e-3)
    np.testing.assert_allclose(imu.gyro[0], [1e-3, 2e-3, 3e-3])
    np.testing.assert_allclose(imu.mag[0], [0.3, 0.0, 0.45])
    np.testing.assert_allclose(imu.temp_c, 31.5)
    np.testing.assert_allclose(np.diff(rec["SCALED_IMU"]["t_boot"]), 0.02)

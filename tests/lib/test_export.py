"""mcsensors.export: the flight stacks' parameter names, equal to the documented ones and to today's exporters."""

import numpy as np
import pytest

from mcsensors import accelerometer, magnetometer
from mcsensors.export import ardupilot_names, offsets_scales, px4_names

# From the PX4 and ArduPilot parameter references: no table may invent a key.
DOCUMENTED = {
    "CAL_ACC0_XOFF", "CAL_ACC0_XSCALE", "CAL_GYRO0_XOFF", "CAL_MAG0_XOFF", "CAL_MAG0_XSCALE", "CAL_MAG0_XODIAG",
    "CAL_MAG0_YODIAG", "CAL_MAG0_ZODIAG", "INS_ACCOFFS_X", "INS_ACCSCAL_X", "INS_GYROFFS_X", "INS_GYR2OFFS_X",
    "COMPASS_OFS_X", "COMPASS_DIA_X", "COMPASS_ODI_X", "COMPASS_OFS2_X",
}


def _all_names():
    out = set()
    for sensor in ("accel", "gyro", "mag"):
        for i in range(3):
            for table in (px4_names(sensor, i), ardupilot_names(sensor, i)):
                out.update(n for names in table.values() for n in names)
    return out


def test_documented_names_are_in_the_tables():
    assert DOCUMENTED <= _all_names()


def _diagonal_acc(scale=(1.01, 1.0, 0.99), b=(0.1, -0.2, 0.3)):
    return accelerometer.from_imu_tk(**dict.fromkeys(accelerometer.IMU_TK_KEYS[:6], 0.0), scale=list(scale),
                                     bias=[-v for v in b])


def test_accelerometer_exporters_use_the_tables():
    cal = _diagonal_acc()
    for i in range(3):
        px4, ap = px4_names("accel", i), ardupilot_names("accel", i)
        assert list(accelerometer.to_px4(cal, instance=i)) == [n for pair in zip(px4["OFF"], px4["SCALE"]) for n in pair]
        assert list(accelerometer.to_ardupilot(cal, instance=i)) == [n for pair in zip(ap["OFFS"], ap["SCAL"])
                                                                     for n in pair]
    assert accelerometer.to_px4(cal, instance=3)["CAL_ACC3_ZSCALE"] == 0.99


def _compass_calibration():
    rng = np.random.default_rng(0)
    raw = magnetometer.simulate_raw(magnetometer.field_directions(300, rng=rng), field=0.5,
                                    hard_iron=[0.1, -0.05, 0.2], noise_std=1e-3, rng=rng)
    return magnetometer.calibrate(raw, model="ellipsoid")


def test_compass_exporters_use_the_tables():
    cal = _compass_calibration()
    for i in range(3):
        ap = ardupilot_names("mag", i)
        assert list(magnetometer.to_ardupilot(cal, instance=i)) == ap["OFS"] + ap["DIA"] + ap["ODI"]
    for i in range(4):
        px4 = px4_names("mag", i)
        assert list(magnetometer.to_px4(cal, instance=i)) == px4["OFF"] + px4["SCALE"] + px4["ODIAG"]
    keys = (set(magnetometer.to_px4(cal)) | set(magnetometer.to_ardupilot(cal))
            | set(magnetometer.to_ardupilot(cal, instance=1)))
    assert {n for n in DOCUMENTED if n.startswith(("CAL_MAG", "COMPASS"))} <= keys


def test_gyro_names():
    assert ardupilot_names("gyro", 0)["OFFS"] == ["INS_GYROFFS_X", "INS_GYROFFS_Y", "INS_GYROFFS_Z"]
    assert ardupilot_names("gyro", 1)["OFFS"][0] == "INS_GYR2OFFS_X"
    assert px4_names("gyro", 3) == {"OFF": ["CAL_GYRO3_XOFF", "CAL_GYRO3_YOFF", "CAL_GYRO3_ZOFF"]}


def test_bad_sensor_and_instance():
    with pytest.raises(ValueError, match="sensor must be 'accel', 'gyro' or 'mag', got 'baro'"):
        px4_names("baro")
    with pytest.raises(ValueError, match=r"^ArduPilot has compass instances 0, 1 and 2, got 3$"):
        ardupilot_names("mag", 3)
    with pytest.raises(ValueError, match=r"^PX4 has accelerometer instances 0, 1, 2 and 3, got -1$"):
        px4_names("accel", -1)
    with pytest.raises(ValueError, match="got True"):
        ardupilot_names("accel", True)


def test_offsets_scales_is_the_accelerometer_helper():
    cal = _diagonal_acc()
    off, scl = offsets_scales(cal.T, cal.K, cal.b, "PX4")
    assert off.tolist() == [-0.1, 0.2, -0.3] and scl.tolist() == [1.01, 1.0, 0.99]
    p = accelerometer.to_px4(cal)
    assert [p[n] for n in px4_names("accel")["OFF"]] == off.tolist()
    T = np.eye(3)
    T[0, 1] = 0.01
    with pytest.raises(ValueError, match=r"PX4 stores offsets and scales only.*model='diagonal'"):
        offsets_scales(T, cal.K, cal.b, "PX4")


# ---- imu_tk files ------------------------------------------------------------------------------

def test_imu_tk_file_round_trip_for_both_sensors(tmp_path):
    from mcsensors import gyroscope
    from mcsensors.export import read_imu_tk, write_imu_tk

    d = {"mis_yz": 0.01, "mis_zy": -0.02, "mis_zx": 0.015, "mis_xz": 0.005, "mis_xy": -0.01, "mis_yx": 0.02,
         "scale": np.array([1e-3, 2e-3, 1e-3]), "bias": np.array([5.0, -3.0, 1.0])}
    gyro = gyroscope.from_imu_tk(**d)
    write_imu_tk(gyro, tmp_path / "test_imu_gyro.calib")
    back = read_imu_tk(tmp_path / "test_imu_gyro.calib", kind="gyro")
    assert type(back) is type(gyro)
    np.testing.assert_array_equal(back.params, gyro.params)
    write_imu_tk(d, tmp_path / "dict.calib")                       # the to_imu_tk dict itself
    assert (tmp_path / "dict.calib").read_text() == (tmp_path / "test_imu_gyro.calib").read_text()
    acc = _diagonal_acc()
    write_imu_tk(acc, tmp_path / "test_imu_acc.calib")
    back = read_imu_tk(tmp_path / "test_imu_acc.calib", kind="acc")
    assert back.model == "diagonal" and np.array_equal(back.params, acc.params)


def test_read_imu_tk_errors(tmp_path):
    from mcsensors.export import read_imu_tk

    with pytest.raises(ValueError, match="unknown kind 'mag'"):
        read_imu_tk(tmp_path / "x.calib", kind="mag")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_imu_tk(tmp_path / "x.calib")
    (tmp_path / "x.calib").write_text("1 0 0 0 1 0 0 0 1\n\n1 0 0 0 1 0 0 0 1\n\nnan 0 x\n")
    with pytest.raises(ValueError, match="other than numbers"):
        read_imu_tk(tmp_path / "x.calib")
    (tmp_path / "x.calib").write_text("2 0 0 0 1 0 0 0 1\n\n1 0 0 0 1 0 0 0 1\n\n0 0 0\n")
    with pytest.raises(ValueError, match="unit diagonal"):
        read_imu_tk(tmp_path / "x.calib")

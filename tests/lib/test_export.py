"""mcsensors.export: the flight stacks' parameter names, equal to the documented ones and to today's exporters."""

import numpy as np
import pytest

from mcsensors import accelerometer, magnetometer
from mcsensors.export import ardupilot_names, offsets_scales, px4_names

# From the PX4 and ArduPilot parameter references (API-PLAN §5): no table may invent a key.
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


def test_accelerometer_names_are_today_s():
    for i in range(3):
        px4 = px4_names("accel", i)
        assert px4["OFF"] + px4["SCALE"] == [accelerometer._PX4.format(i=i, ax=ax, what=w)
                                            for w in ("OFF", "SCALE") for ax in "XYZ"]
        ap = ardupilot_names("accel", i)
        assert ap["OFFS"] == [accelerometer._AP_OFF[i].format(ax=ax) for ax in "XYZ"]
        assert ap["SCAL"] == [accelerometer._AP_SCL[i].format(ax=ax) for ax in "XYZ"]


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
    cal = accelerometer.from_imu_tk(np.eye(3), np.diag([1.01, 1.0, 0.99]), [0.1, -0.2, 0.3])
    for a, b in zip(offsets_scales(cal.T, cal.K, cal.b, "PX4"), accelerometer._offsets_scales(cal, "PX4")):
        assert np.array_equal(a, b)
    T = np.eye(3)
    T[0, 1] = 0.01
    with pytest.raises(ValueError, match=r"PX4 stores offsets and scales only.*model='diagonal'"):
        offsets_scales(T, cal.K, cal.b, "PX4")

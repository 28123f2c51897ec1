"""mcsensors.sixpos: face detection and the six-position calibration."""

import numpy as np
import pytest

from mcsensors import accelerometer, sixpos

G = accelerometer.G
TRUTH = np.array([1.03, 0.97, 1.01, 0.3, -0.4, 0.2])  # s_x s_y s_z b'_x b'_y b'_z

# the specific force (pointing up) in the body frame, FRD, for each face down
UP = {
    "level": [0, 0, -1], "upside down": [0, 0, 1],
    "nose down": [-1, 0, 0], "nose up": [1, 0, 0],
    "left side": [0, 1, 0], "right side": [0, -1, 0],
}


def _tilt(u, angle, rng):
    """``u`` turned by ``angle`` (rad) towards a random perpendicular direction."""
    u = np.asarray(u, float)
    v = np.cross(u, rng.standard_normal(3))
    v /= np.linalg.norm(v)
    return np.cos(angle) * u + np.sin(angle) * v


def pose(face, rng, n=200, noise=0.02, truth=TRUTH, tilt=0.0):
    u = _tilt(UP[face], tilt, rng) if tilt else np.asarray(UP[face], float)
    return accelerometer.simulate_static_poses(truth, n_poses=1, samples_per_pose=n, noise_std=noise,
                                               directions=u[None], rng=rng)


def six(rng, **kwargs):
    return {f: pose(f, rng, **kwargs) for f in sixpos.FACES}


# --- face_down -------------------------------------------------------------------

@pytest.mark.parametrize("face", sixpos.FACES)
def test_face_down_each_face(face):
    rng = np.random.default_rng(1)
    assert sixpos.face_down(G * np.asarray(UP[face], float)) == face
    # uncalibrated raw readings, tilted by 20 degrees
    assert sixpos.face_down(pose(face, rng, tilt=np.deg2rad(20)).mean(axis=0)) == face


@pytest.mark.parametrize("mean", [[0, 6.93, -6.93],      # 45 degrees between two faces
                                  [0, 0, -3.0],           # far from g
                                  [0, 0, 0]])
def test_face_down_refuses_off_face(mean):
    with pytest.raises(ValueError, match="not resting on a face"):
        sixpos.face_down(mean)


def test_face_down_bad_input():
    with pytest.raises(ValueError, match="three finite"):
        sixpos.face_down([0, 0])
    with pytest.raises(ValueError, match="three finite"):
        sixpos.face_down([0, np.nan, -9.8])
    with pytest.raises(ValueError, match="positive"):
        sixpos.face_down([0, 0, -9.8], tol=0)


# --- the procedure -----------------------------------------------------------------

@pytest.mark.parametrize("seed", range(3))
def test_recovers_ground_truth(seed):
    rng = np.random.default_rng(seed)
    truth = np.r_[rng.uniform(0.9, 1.1, 3), rng.normal(0, 0.5, 3)]
    cal = sixpos.SixPositionCalibration()
    for face, x in six(rng, truth=truth).items():
        assert cal.add_pose(x) == face
    assert cal.missing == () and len(cal) == 6
    res = cal.solve()
    assert res.passed and res.message == ""
    assert res.faces == sixpos.FACES
    np.testing.assert_allclose(res.closed_form, truth, atol=5e-3)
    np.testing.assert_allclose(res.calibration.params, truth, atol=5e-3)
    # the fitness is the RMS radial noise, about 0.02
    assert res.fitness == pytest.approx(0.02, rel=0.1)
    assert res.fitness == pytest.approx(np.sqrt(res.calibration.cost_after / (6 * 200)))
    assert res.fitness == pytest.approx(res.calibration.rms)
    assert res.max_fitness == pytest.approx(np.sqrt(0.1))


def test_closed_form_formula():
    rng = np.random.default_rng(5)
    cal = sixpos.SixPositionCalibration()
    for x in six(rng).values():
        cal.add_pose(x)
    m = dict(zip(cal.faces, cal.means))
    up, down = m["nose up"][0], m["nose down"][0]
    s_x, b_x = cal.closed_form()[[0, 3]]
    assert s_x == pytest.approx(2 * G / (up - down)) and b_x == pytest.approx(-(up + down) / 2)


def test_refinement_absorbs_tilted_poses():
    rng = np.random.default_rng(11)
    cal = sixpos.SixPositionCalibration()
    for x in six(rng, tilt=np.deg2rad(12), n=400, noise=0.005).values():
        cal.add_pose(x)
    res = cal.solve()
    assert res.passed
    err_cf = np.abs(res.closed_form - TRUTH).max()
    err_lm = np.abs(res.calibration.params - TRUTH).max()
    assert err_lm < 0.5 * err_cf, (err_lm, err_cf)
    assert err_lm < 0.03


def test_refuses_a_repeated_pose():
    rng = np.random.default_rng(2)
    cal = sixpos.SixPositionCalibration()
    cal.add_pose(pose("level", rng))
    cal.add_pose(pose("nose up", rng))
    with pytest.raises(ValueError, match=r"from pose 1 \('level'\).*still missing: left side"):
        cal.add_pose(pose("level", rng, tilt=np.deg2rad(20)))
    assert cal.faces == ("level", "nose up")


def test_refuses_a_moving_pose():
    rng = np.random.default_rng(3)
    cal = sixpos.SixPositionCalibration()
    with pytest.raises(ValueError, match=r"not still.*max_std = 0.25"):
        cal.add_pose(pose("level", rng, noise=0.5))
    assert len(cal) == 0


def test_refuses_a_pose_not_on_a_face():
    rng = np.random.default_rng(4)
    cal = sixpos.SixPositionCalibration()
    with pytest.raises(ValueError, match="not resting on a face"):
        cal.add_pose(pose("level", rng, tilt=np.deg2rad(45)))


def test_add_pose_bad_shape():
    cal = sixpos.SixPositionCalibration()
    with pytest.raises(ValueError, match="shape"):
        cal.add_pose(np.zeros((3, 50)))
    with pytest.raises(ValueError, match="at least 2"):
        cal.add_pose(np.zeros((1, 3)))


def test_too_few_poses_names_the_missing_faces():
    rng = np.random.default_rng(6)
    cal = sixpos.SixPositionCalibration()
    for face in ("level", "left side", "nose down", "upside down"):
        cal.add_pose(pose(face, rng))
    res = cal.solve()
    assert not res.passed and res.calibration is None and np.isnan(res.fitness)
    assert "4 of the six poses" in res.message and "missing: right side, nose up" in res.message


def test_a_face_twice_fails_and_can_be_removed():
    rng = np.random.default_rng(7)
    cal = sixpos.SixPositionCalibration()
    faces = [f for f in sixpos.FACES if f != "upside down"]
    for f in faces:
        cal.add_pose(pose(f, rng))
    # two 'level' poses, tilted 26 degrees nose up and nose down: 52 degrees apart, so both are
    # accepted, and the six poses lack 'upside down'
    cal.remove_pose("level")
    cal.add_pose(accelerometer.simulate_static_poses(
        TRUTH, n_poses=1, samples_per_pose=200, noise_std=0.02, directions=[[np.sin(0.45), 0, -np.cos(0.45)]], rng=rng))
    cal.add_pose(accelerometer.simulate_static_poses(
        TRUTH, n_poses=1, samples_per_pose=200, noise_std=0.02, directions=[[-np.sin(0.45), 0, -np.cos(0.45)]], rng=rng))
    assert cal.faces.count("level") == 2
    res = cal.solve()
    assert not res.passed
    assert "missing: upside down" in res.message and "level (2 times)" in res.message
    with pytest.raises(ValueError, match="exactly once|missing"):
        cal.closed_form()
    cal.remove_pose("level")
    cal.add_pose(pose("level", rng))
    cal.add_pose(pose("upside down", rng))
    assert cal.solve().passed


def test_huge_noise_fails_on_fitness():
    rng = np.random.default_rng(8)
    cal = sixpos.SixPositionCalibration(max_std=2.0)        # let noisy poses in
    for x in six(rng, noise=0.5).values():
        cal.add_pose(x)
    res = cal.solve()
    assert not res.passed and res.fitness > np.sqrt(0.1)
    assert "fitness" in res.message and "exceeds max_fitness 0.316 m/s²" in res.message
    assert res.calibration is not None                       # the fit is there to inspect
    # the threshold is the user's to set
    loose = sixpos.SixPositionCalibration(max_std=2.0, max_fitness=1.0)
    for f in sixpos.FACES:
        loose.add_pose(pose(f, rng, noise=0.5))
    assert loose.solve().passed


def test_a_disturbed_pose_fails_on_plausibility():
    rng = np.random.default_rng(9)
    cal = sixpos.SixPositionCalibration()
    for face, x in six(rng).items():
        if face == "upside down":
            x = x - [0, 0, 4.0]                              # recorded while still being lowered
        cal.add_pose(x)
    res = cal.solve()
    assert not res.passed
    assert "s_z" in res.message and "outside [0.8, 1.2]" in res.message


def test_remove_pose_errors():
    cal = sixpos.SixPositionCalibration()
    with pytest.raises(ValueError, match="unknown face"):
        cal.remove_pose("sideways")
    with pytest.raises(ValueError, match="no pose on 'level'"):
        cal.remove_pose("level")


@pytest.mark.parametrize("kwargs, match", [({"g": 0}, "g must"), ({"max_std": -1}, "max_std"),
                                           ({"max_fitness": 0}, "max_fitness"),
                                           ({"scale_range": (1.2, 0.8)}, "scale_range")])
def test_constructor_validates(kwargs, match):
    with pytest.raises(ValueError, match=match):
        sixpos.SixPositionCalibration(**kwargs)


# --- the shared result shape and the old spellings (issue 20) -------------------------------------

def test_result_has_a_short_repr_and_the_old_names_warn():
    rng = np.random.default_rng(20)
    cal = sixpos.SixPositionCalibration()
    for x in six(rng).values():
        cal.add_pose(x)
    res = cal.solve()
    assert len(repr(res)) <= 300 and repr(res).startswith("SixPositionResult(passed=True")
    with pytest.warns(DeprecationWarning, match="SixPositionResult.passed"):
        assert res.ok is True
    with pytest.warns(DeprecationWarning, match="SixPositionResult.message"):
        assert res.reason == ""
    with pytest.warns(DeprecationWarning, match="max_fitness"):
        assert res.threshold == pytest.approx(0.1)
    with pytest.warns(DeprecationWarning, match="max_fitness"):
        assert cal.fitness_threshold == pytest.approx(0.1)


@pytest.mark.parametrize("noise, ms", [(0.5, 1.0), (0.3, 0.1), (0.33, 0.1), (0.02, 0.001)])
def test_old_fitness_threshold_gives_the_same_decisions(noise, ms):
    rng = np.random.default_rng(21)
    poses = {f: pose(f, rng, noise=noise) for f in sixpos.FACES}
    with pytest.warns(DeprecationWarning, match="fitness_threshold"):
        old = sixpos.SixPositionCalibration(max_std=2.0, fitness_threshold=ms)
    new = sixpos.SixPositionCalibration(max_std=2.0, max_fitness=np.sqrt(ms))
    for x in poses.values():
        old.add_pose(x)
        new.add_pose(x)
    a, b = old.solve(), new.solve()
    assert a.passed == b.passed
    assert a.passed == (a.fitness ** 2 <= ms)                 # the mean-square rule of before
    with pytest.raises(TypeError, match="only max_fitness"), pytest.warns(DeprecationWarning):
        sixpos.SixPositionCalibration(fitness_threshold=0.1, max_fitness=0.5)


def test_old_positional_g_warns():
    with pytest.warns(DeprecationWarning, match="g=9.81"):
        cal = sixpos.SixPositionCalibration(9.81)
    assert cal.g == 9.81
    with pytest.warns(DeprecationWarning, match="g=9.8"):
        assert sixpos.face_down([0, 0, -9.8], 9.8) == "level"

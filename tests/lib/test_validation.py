"""mcsensors.validation: every error path, every accepted input kind, and today's wording kept."""

import re

import numpy as np
import pytest

from mcsensors import noise, static, thermal, triaxial
from mcsensors import validation as v


def same_message(old, new, *args, exc=ValueError, **kwargs):
    """``old`` and ``new`` raise ``exc`` with the same message for the same bad input."""
    with pytest.raises(exc) as a:
        old(*args, **kwargs)
    with pytest.raises(exc) as b:
        new()
    assert str(a.value) == str(b.value)


# -- samples -----------------------------------------------------------------------------------
@pytest.mark.parametrize("x", [[[0, 0, 1]], np.zeros((4, 3), int), np.zeros((4, 3), np.float32), ((1, 2, 3),)])
def test_samples_accepts_lists_int_float32_and_tuples(x):
    out = v.samples(x)
    assert out.dtype == float and out.shape == (len(out), 3)


def test_samples_other_columns():
    assert v.samples(np.zeros((5, 2)), "points", cols=2).shape == (5, 2)
    with pytest.raises(ValueError, match=re.escape("points must have shape (N, 2), one sample per row; got shape (5, 3)")):
        v.samples(np.zeros((5, 3)), "points", cols=2)


@pytest.mark.parametrize("bad", [np.zeros((3, 5)), np.zeros(3), np.zeros((4, 2)),
                                 np.array([[0, 0, 1], [np.nan, 0, 0.0], [np.inf, 0, 0]])])
def test_samples_messages_are_check_samples(bad):
    same_message(triaxial.check_samples, lambda: v.samples(bad, "acc"), bad, "acc")


def test_samples_min_rows_and_non_numbers():
    same_message(triaxial.check_samples, lambda: v.samples(np.zeros((2, 3)), "mag", min_rows=7),
                 np.zeros((2, 3)), "mag", min_rows=7)
    with pytest.raises(ValueError, match="acc must be numbers, got list"):
        v.samples([["a", "b", "c"]], "acc")
    with pytest.raises(ValueError, match="transpose"):
        v.samples(np.zeros((3, 100)), "acc")


# -- vector, trailing3 -------------------------------------------------------------------------
def test_vector_accepts_lists_and_arrays_and_keeps_gnss_wording():
    assert v.vector((1, 2, 3), "r").tolist() == [1.0, 2.0, 3.0]
    assert v.vector(np.arange(4), "q", size=4).shape == (4,)
    for bad, msg in (([1, 2], "x_ref must be one ECEF position of shape (3,), got (2,)"),
                     ([[1, 2, 3]], "x_ref must be one ECEF position of shape (3,), got (1, 3)"),
                     ([np.nan, 0, 0], "x_ref contains NaN or inf")):
        with pytest.raises(ValueError, match=re.escape(msg)):   # the wording gnss had (gnss now calls vector)
            v.vector(bad, "x_ref", what="one ECEF position")


def test_trailing3():
    assert v.trailing3([1, 2, 3], "v").shape == (3,)
    assert v.trailing3(np.zeros((2, 4, 3)), "v").shape == (2, 4, 3)
    for bad, shape in (([1, 2], (2,)), (np.zeros((3, 2)), (3, 2)), (5.0, ())):
        with pytest.raises(ValueError, match=re.escape(f"v must have shape (3,) or (N, 3), got {shape}")):
            v.trailing3(bad, "v")                                 # the wording gnss had


# -- series, same_length -----------------------------------------------------------------------
def test_series_accepts_lists_arrays_nan_and_scalars():
    assert v.series([1, 2, 3], "d (m)").dtype == float
    assert np.isnan(v.series([1.0, np.nan], "d (m)", allow_nan=True)[1])
    assert v.series(2.0, "h (m)", scalar=True).shape == ()


# the wording ultrasonic had (it calls series now, through ultrasonic._values)
@pytest.mark.parametrize("bad, allow_nan, message", [([1.0, np.nan], False, "contains NaN or inf (first at index 1)"),
                                                     ([1.0, np.inf], True, "contains inf (first at index 1)"),
                                                     ([np.inf], False, "contains NaN or inf (first at index 0)")])
def test_series_messages_are_ultrasonic_array(bad, allow_nan, message):
    with pytest.raises(ValueError, match="^" + re.escape("d (m) " + message) + "$"):
        v.series(bad, "d (m)", allow_nan=allow_nan)


def test_series_shape_length_and_non_numbers():
    with pytest.raises(ValueError, match=re.escape("h (m) must be a 1-D array, one value per sample; got shape ()")):
        v.series(2.0, "h (m)")
    with pytest.raises(ValueError, match=re.escape("got shape (2, 2)")):
        v.series(np.zeros((2, 2)), "h (m)", scalar=True)
    with pytest.raises(ValueError, match="rho has 1 values, at least 3 are needed"):
        v.series([1.0], "rho", min_len=3)
    with pytest.raises(ValueError, match=r"^d \(m\) must be numbers, got str$"):
        v.series("abc", "d (m)")


def test_same_length_broadcasts_scalars_and_keeps_ultrasonic_wording():
    assert v.same_length(d=np.zeros(5), theta=np.zeros(5), phi=0.0) == (5,)
    assert v.same_length(a=1.0) == ()
    with pytest.raises(ValueError, match="^" + re.escape("array lengths do not match: d (5,), theta (4,); pass one "
                                                         "value per sample (or a scalar)") + "$"):
        v.same_length(d=np.zeros(5), theta=np.zeros(4))


# -- times -------------------------------------------------------------------------------------
def test_times_accepts_lists_arrays_irregular_and_unknown_n():
    assert v.times([0.0, 0.01, 0.02], 3).tolist() == [0.0, 0.01, 0.02]
    assert v.times(np.array([0.0, 0.1, 1.0]), regular=False).shape == (3,)
    assert v.times([5.0], min_samples=1).tolist() == [5.0]


@pytest.mark.parametrize("t, n, kw", [
    (np.zeros((2, 2)), 2, {}),                                     # not 1-D
    ([0.0, 0.1], 3, {"what": "acc"}),                              # wrong count
    ([0.0, np.nan, 0.2], 3, {}),                                   # NaN
    ([0.0], 1, {}),                                                # too few
    (np.r_[np.arange(10) * 0.01, 1.0], 11, {}),                    # a gap
])
def test_times_messages_are_check_times(t, n, kw):
    same_message(static.check_times, lambda: v.times(t, n, **kw), t, n, **kw)


def test_times_not_increasing_prints_plain_numbers():
    # check_times shows numpy 2's np.float64(0.1) here; otherwise the message is the same.
    with pytest.raises(ValueError) as old:
        static.check_times([0.0, 0.1, 0.1], 3)
    with pytest.raises(ValueError, match=re.escape("t[2] = 0.1 follows t[1] = 0.1: sort the samples")) as new:
        v.times([0.0, 0.1, 0.1], 3)
    assert re.sub(r"np\.float64\(([^)]*)\)", r"\1", str(old.value)) == str(new.value)


# -- generator, positive, count ----------------------------------------------------------------
def test_generator():
    rng = np.random.default_rng(1)
    assert v.generator(rng) is rng and v.generator(rng, needed=False) is rng
    assert v.generator(None, needed=False) is None
    for bad in (None, 0, np.random.RandomState(0)):
        same_message(noise._check_rng, lambda: v.generator(bad), bad)


def test_positive():
    assert v.positive(9.8, "g") == 9.8 and v.positive(np.float32(2), "g") == 2.0 and v.positive(3, "g") == 3.0
    for bad in (0.0, -1.0, np.nan, np.inf, "abc", None):
        with pytest.raises(ValueError, match=r"^field_norm must be a positive number, got "):
            v.positive(bad, "field_norm")


def test_count():
    assert v.count(3, "n") == 3 and type(v.count(np.int64(3), "n")) is int
    for bad in (0, -2, 2.0, True, "3"):
        same_message(noise._check_n, lambda: v.count(bad, "the number of samples n"), bad)


# -- temperatures ------------------------------------------------------------------------------
def test_temperatures_accept_scalars_lists_and_arrays():
    assert v.temperatures_c(25).tolist() == [25.0]
    assert v.temperatures_c([20, 30], n=2).dtype == float
    assert v.PLAUSIBLE_C == thermal.PLAUSIBLE_C


@pytest.mark.parametrize("bad, n", [(np.zeros((2, 2)), None), ([20.0, 21.0], 3), ([20.0, np.nan], None),
                                    ([298.15, 300.0], None), ([-150.0], None)])
def test_temperature_messages_are_thermal(bad, n):
    same_message(thermal._check_temp, lambda: v.temperatures_c(bad, "temp_c", n), bad, "temp_c", n)


# -- window_samples, span ----------------------------------------------------------------------
def test_window_samples_rounds_to_odd():
    t = np.arange(1000) / 100.0
    assert v.window_samples(1.01, t) == 101
    assert v.window_samples(1.0, t) == 101          # 100 is even: rounded up
    assert v.window_samples(0.03, t) == 3


def _static_window_error(window, t):
    """static_intervals's own message for ``window`` (the source of window_samples)."""
    rng = np.random.default_rng(0)
    acc = np.array([0.0, 0.0, -9.8]) + 0.01 * rng.standard_normal((len(t), 3))
    static.static_intervals(t, acc, window=window, t_init=1.0)


@pytest.mark.parametrize("window", [0.01, 20.0, -1.0, np.nan])
def test_window_samples_messages_are_static_intervals(window):
    t = np.arange(1000) / 100.0
    same_message(_static_window_error, lambda: v.window_samples(window, t), window, t)


def test_window_samples_needs_time_stamps():
    with pytest.raises(ValueError, match="window must be a positive duration in seconds, got 'a'"):
        v.window_samples("a", np.arange(10.0))
    with pytest.raises(ValueError, match="at least 2 time stamps"):
        v.window_samples(1.0, [0.0])


def test_span_mask_and_thermal_wording():
    t = [0.0, 1.0, 2.0, 3.0]
    assert v.span((1.0, 3.0), t).tolist() == [False, True, True, False]
    assert v.span(np.array([0, 10]), np.arange(3.0)).all()
    x = np.arange(12.0).reshape(4, 3)
    for bad in ((3.0, 1.0), (5.0, 6.0)):
        same_message(thermal.window_mean, lambda: v.span(bad, t, name="window"), t, x, bad)
    with pytest.raises(ValueError, match=r"a span must be a pair \(start, stop\) in seconds, got 3.0"):
        v.span(3.0, t)
    with pytest.raises(ValueError, match="a span must be a pair"):
        v.span((1.0, 2.0, 3.0), t)


# -- choice, file ------------------------------------------------------------------------------
def test_choice():
    assert v.choice("lecture", triaxial.MODELS, "model") == "lecture"
    assert v.choice(np.str_("diagonal"), triaxial.MODELS, "model") == "diagonal"
    same_message(triaxial.param_names, lambda: v.choice("full", triaxial.MODELS, "model"), "full")
    for bad in ("full", None, 1, np.array(["lecture"]), ["lecture"]):
        with pytest.raises(ValueError, match="^unknown model .*: choose one of 'lecture', "):
            v.choice(bad, triaxial.MODELS, "model")
    assert v.choice(2, (1, 2, 3), "order") == 2


def test_file(tmp_path):
    f = tmp_path / "a.tlog"
    f.write_bytes(b"")
    assert v.file(f, "a MAVLink .tlog") == f and v.file(str(f)) == f
    missing = tmp_path / "b.tlog"
    with pytest.raises(FileNotFoundError, match=re.escape(f"{missing} does not exist (expected a MAVLink .tlog)") + "$"):
        v.file(missing, "a MAVLink .tlog")      # mavlink._check_file's wording (mavlink now calls v.file)
    with pytest.raises(FileNotFoundError, match=r"b.tlog does not exist$"):
        v.file(missing)
    with pytest.raises(FileNotFoundError, match=r"is a directory, not a file \(expected a log\)"):
        v.file(tmp_path, "a log")

"""mcsensors._compat: every old spelling warns, names the new one, and still works."""

import sys
import types
import warnings

import pytest

from mcsensors._compat import deprecated_alias, deprecation_message, keyword_only, module_getattr, renamed

PREFIX = r"^mcsensors: "
SUFFIX = " is deprecated and will be removed after this release; use "


def test_message_wording():
    assert deprecation_message("a", "b") == "mcsensors: a" + SUFFIX + "b"


@renamed(field_norm="target_norm", t0="t_ref")
def fit(x, *, target_norm=1.0, t_ref=0.0):
    return x, target_norm, t_ref


def test_renamed_keyword_warns_and_works():
    with pytest.warns(DeprecationWarning, match=PREFIX + r"fit\(field_norm=\)" + SUFFIX + r"fit\(target_norm=\)$"):
        assert fit(1, field_norm=50.0) == (1, 50.0, 0.0)
    with pytest.warns(DeprecationWarning, match=r"use fit\(t_ref=\)") as rec:
        assert fit(1, t0=3.0) == (1, 1.0, 3.0)
    assert len(rec) == 1
    assert rec[0].filename == __file__  # points at the caller, not at _compat


def test_renamed_new_spelling_is_silent_and_both_is_an_error():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert fit(1, target_norm=2.0) == (1, 2.0, 0.0)
    with pytest.raises(TypeError, match=r"got both field_norm= \(deprecated\) and target_norm=: pass only target_norm="):
        fit(1, field_norm=1.0, target_norm=2.0)
    assert fit.__name__ == "fit" and fit.__deprecated_keywords__ == {"field_norm": "target_norm", "t0": "t_ref"}


@keyword_only(2)
def calibrate(samples, g, *, model="diagonal", solver="lm"):
    return samples, g, model, solver


def test_keyword_only_maps_extra_positionals_with_a_warning():
    with pytest.warns(DeprecationWarning,
                      match=PREFIX + r"calibrate\(samples, g, 'lecture'\)" + SUFFIX
                      + r"calibrate\(samples, g, model='lecture'\)$") as rec:
        assert calibrate([1], 9.8, "lecture") == ([1], 9.8, "lecture", "lm")
    assert rec[0].filename == __file__
    with pytest.warns(DeprecationWarning, match=r"model='lecture', solver='minpack'"):
        assert calibrate([1], 9.8, "lecture", "minpack") == ([1], 9.8, "lecture", "minpack")


def test_keyword_only_new_call_is_silent_and_errors_are_clear():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert calibrate([1], 9.8, model="lecture") == ([1], 9.8, "lecture", "lm")
    with pytest.raises(TypeError, match="at most 2 options, but 5 were given"):
        calibrate(1, 2, 3, 4, 5)
    with pytest.raises(TypeError, match="model both by position and by keyword"):
        calibrate(1, 2, "lecture", model="diagonal")
    with pytest.raises(TypeError, match=r"keyword_only\(1\): f has 2 positional parameters"):
        keyword_only(1)(_two)


def _two(a, b):
    pass


_two.__name__ = "f"


class Calibration:
    def __init__(self):
        self.names = ("s_x", "s_y")

    param_names = deprecated_alias("param_names", "names")


def test_deprecated_alias_reads_and_writes_the_new_attribute():
    c = Calibration()
    with pytest.warns(DeprecationWarning, match=PREFIX + r"Calibration\.param_names" + SUFFIX + r"Calibration\.names$") as rec:
        assert c.param_names == ("s_x", "s_y")
    assert rec[0].filename == __file__
    with pytest.warns(DeprecationWarning, match="use Calibration.names"):
        c.param_names = ("a",)
    assert c.names == ("a",)
    assert "names" in Calibration.param_names.__doc__


def test_module_getattr_for_moved_constants():
    mod = types.ModuleType("mcsensors._fake")
    calls = []
    mod.__getattr__ = module_getattr("mcsensors._fake", {
        "G_MAVLINK": ("mcsensors.constants.G0", lambda: calls.append(1) or 9.80665)})
    sys.modules["mcsensors._fake"] = mod
    try:
        with pytest.warns(DeprecationWarning,
                          match=PREFIX + r"mcsensors\._fake\.G_MAVLINK" + SUFFIX + r"mcsensors\.constants\.G0$"):
            from mcsensors._fake import G_MAVLINK
        assert G_MAVLINK == 9.80665 and calls == [1]
        with pytest.warns(DeprecationWarning):
            assert mod.G_MAVLINK == 9.80665
        with pytest.raises(AttributeError, match="module 'mcsensors._fake' has no attribute 'NOPE'"):
            mod.NOPE  # noqa: B018
        assert not hasattr(mod, "ALSO_NOT")
    finally:
        del sys.modules["mcsensors._fake"]


class Model:
    @keyword_only(2)
    @renamed(t0="t_ref")
    def bias(self, t, *, t_ref=0.0):
        return t - t_ref


def test_helpers_on_methods():
    m = Model()
    with pytest.warns(DeprecationWarning, match=r"use bias\(t, t_ref=1.0\)"):
        assert m.bias(3.0, 1.0) == 2.0
    with pytest.warns(DeprecationWarning, match=r"use bias\(t_ref=\)"):
        assert m.bias(3.0, t0=2.0) == 1.0

"""mcsensors.grading: messages students read, and the switch that hides the reference."""

import numpy as np
import pytest

from mcsensors import accelerometer, grading


def test_assert_close_names_the_entry():
    with pytest.raises(AssertionError, match=r"b_a\[2\] is 3"):
        grading.assert_close("b_a", [1, 2, 3], [1, 2, 4])


def test_assert_shape_messages():
    with pytest.raises(AssertionError, match=r"shape \(3,\)"):
        grading.assert_shape("b_a", np.zeros(4), (3,))
    with pytest.raises(AssertionError, match="NaN"):
        grading.assert_shape("b_a", [np.nan, 0, 0], (3,))
    with pytest.raises(AssertionError, match="array of numbers"):
        grading.assert_shape("b_a", "abc", (3,))



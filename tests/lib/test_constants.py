"""mcsensors.constants: one place for G and G0, equal to the values the modules use today."""

from mcsensors import accelerometer, barometer, mavlink
from mcsensors.constants import G, G0


def test_values_equal_the_modules_ones():
    # The modules still define their own copies until they import these (issue 20, WP1/WP5).
    assert G == accelerometer.G == 9.8
    assert G0 == barometer.G0 == mavlink.G_MAVLINK == 9.80665
    assert isinstance(G, float) and isinstance(G0, float)

"""mcsensors.constants: one place for G and G0, equal to the values the modules use today."""

from mcsensors import accelerometer, barometer, mavlink
from mcsensors.constants import G, G0


def test_values_equal_the_modules_ones():
    # The modules import these; the old mavlink.G_MAVLINK warns (tested in test_mavlink).
    assert G == accelerometer.G == 9.8
    assert G0 == barometer.G0 == mavlink.G0 == 9.80665
    assert isinstance(G, float) and isinstance(G0, float)

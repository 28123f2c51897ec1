"""Physical and WGS-84 constants of GPS (IS-GPS-200), shared by the modules of :mod:`mcsensors.gnss`.
"""

from __future__ import annotations

#: Speed of light (m/s), IS-GPS-200.
C = 299_792_458.0
#: Earth's rotation rate (rad/s), WGS-84 as used by GPS.
OMEGA_E = 7.2921151467e-5
#: Earth's gravitational constant (m³/s²), as GPS uses it.
GM = 3.986005e14
#: WGS-84 semi-major axis (m) and flattening.
WGS84_A = 6_378_137.0
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)
#: Radius of the GPS orbits (m), about 20 200 km above the ground.
GPS_ORBIT_RADIUS = 26_559_700.0
_F_REL = -4.442807633e-10           # relativistic clock term, s / sqrt(m)
_L1 = 1575.42e6                      # Hz

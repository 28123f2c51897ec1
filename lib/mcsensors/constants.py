"""Physical constants shared by the modules (SI units).

``G`` is the lecture's local gravity, the default wherever a calibration needs ``g``;
``G0`` is standard gravity, used only to convert units (g-units to m/s², the ISA
barometric formula, MAVLink's milli-g).

Examples
--------
>>> G, G0
(9.8, 9.80665)
"""

__all__ = ["G", "G0"]

#: Local gravity (m/s²) of the lecture: the default ``g`` of every calibration.
G = 9.8

#: Standard gravity (m/s²), for unit conversion only (ISO 80000-3; ``mavlink.G_MAVLINK``).
G0 = 9.80665

"""GPS: the pseudorange model, the least-squares fix, DOP, real RINEX data, DGPS and the
measurement model (lecture section 7, GPS模块).

The slides write the pseudorange equation of satellite ``k`` as

.. math:: \\lVert \\mathbf p_{s,k} - \\mathbf p_r\\rVert - \\delta_I
          = \\rho'_k + c\\,(\\delta_{t,k} + \\delta_T), \\qquad k = 1, \\dots, n_s ,

four unknowns (the receiver position ``p_r`` and its clock), so at least four
satellites. In code the same relation is written the way receivers and RTKLIB
write it, one measured pseudorange in terms of what makes it up:

.. math:: \\rho_k = \\lVert \\mathbf R_z(\\omega_e\\tau_k)\\,\\mathbf p_{s,k} - \\mathbf p_r\\rVert
          + b - c\\,\\delta t_{s,k} + I_k + T_k + \\varepsilon_k ,

with ``b = c δt_r`` the receiver clock bias in metres (positive when the
receiver clock is ahead of GPS time), ``δt_{s,k}`` the satellite clock offset
(from the broadcast ephemeris, with the relativistic term and the group delay),
``I_k`` and ``T_k`` the ionospheric and tropospheric delays, and ``R_z(ω_e τ_k)``
the Earth's rotation during the signal's flight time ``τ_k`` (Sagnac effect:
tens of metres if ignored). Once the satellite clock and the atmosphere are
removed, the *corrected* pseudorange is ``ρ_k = ‖R_z p_{s,k} − p_r‖ + b`` and
:func:`solve_position` finds ``p_r`` and ``b`` by Gauss–Newton.

Conventions: ECEF positions in metres (WGS-84), rows ``(N, 3)``; geodetic
``[lat, lon, h]`` in radians and metres; local frames ENU and NED (the course's
earth frame is NED); angles in radians; times in GPS seconds of the week.

What is implemented here (the lecture teaches it): the fix, DOP, the
coordinates, satellite orbits and clocks from the broadcast ephemeris
(IS-GPS-200), Klobuchar and Saastamoinen, DGPS and the measurement model
``ᵉp_GPS = ᵉp + b_p + n_p``. Reading RINEX uses georinex for RINEX 2 navigation
files and the course's own exact readers for the rest (see :mod:`mcsensors.gnss._rinex`).

Multi-GNSS: BeiDou (北斗; BDT = GPST − 14 s, its geostationary satellites' own
frame, ``T_GD1`` for B1I, its Klobuchar-type ionosphere coefficients) and
Galileo (I/NAV with ``BGD(E1, E5b)`` for E1) broadcast orbits and clocks;
:func:`single_point_positions` with ``systems="GC"``, ``"GEC"``, … estimates one
receiver clock plus an inter-system bias per further system; precise orbits
(SP3) and :func:`broadcast_orbit_errors` compare the broadcast ones with them.
Satellites are named ``"G05"``, ``"C05"``, ``"E11"``; a bare integer is a GPS PRN.

The package's files (everything below is re-exported here, so ``from mcsensors import gnss``
and ``gnss.solve_position`` are all a user needs):

========================  =======================================================================
``coordinates.py``        geodetic/ECEF/ENU/NED conversions, azimuth and elevation
``measurement.py``        the pseudorange model (``sagnac_rotation``, ``pseudorange``), simulated
                          constellations, the measurement model (``GRADES``, ``measure``)
``fix.py``                the least-squares fix: ``solve_position``, ``PositionFix``, ``dop``,
                          ``elevation_weights``, the χ² test and RAIM of one fix
``rinex.py``              ``read_rinex_obs``, ``read_rinex_nav``, ``read_sp3`` (parser: ``_rinex.py``)
``ephemeris.py``          satellite orbits and clocks from the broadcast ephemeris; broadcast against
                          precise orbits (``broadcast_orbit_errors``)
``atmosphere.py``         ``klobuchar``, ``klobuchar_bds``, ``saastamoinen``
``spp.py``                single-point positioning of RINEX files: ``prepare_epochs``,
                          ``single_point_positions``, ``PositionSolutions``, ``load_solutions``
``dgps.py``               ``pseudorange_corrections``, ``dgps_positions``
``__main__.py``           ``python -m mcsensors.gnss spp OBS NAV …`` (the program ``rnx2rtkp`` is compared with)
``_constants.py``         ``C``, ``OMEGA_E``, ``GM``, ``WGS84_A``, ``WGS84_F``, ``GPS_ORBIT_RADIUS``
========================  =======================================================================
"""

from __future__ import annotations

import sys as _sys

if _sys.argv[:1] == ["-m"]:
    # python -m mcsensors.gnss (runpy imports this package before __main__, with argv[0] "-m"):
    # a program of small least-squares problems. One BLAS thread: OpenBLAS would otherwise start
    # a thread per core when numpy is imported (30-50 ms of CPU here), and none of these matrices
    # is large enough to use them.
    import os as _os

    _os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from ._constants import C, GM, GPS_ORBIT_RADIUS, OMEGA_E, WGS84_A, WGS84_F
from ._rinex import BDT_MINUS_GPST
from .atmosphere import klobuchar, klobuchar_bds, saastamoinen
from .coordinates import (
    azimuth_elevation,
    ecef_to_enu,
    ecef_to_geodetic,
    ecef_to_ned,
    enu_matrix,
    enu_to_ecef,
    geodetic_to_ecef,
    ned_to_ecef,
)
from .dgps import PseudorangeCorrections, dgps_positions, pseudorange_corrections
from .ephemeris import (
    DEFAULT_CODES,
    FREQUENCIES,
    SYSTEM_NAMES,
    OrbitErrors,
    broadcast_orbit_errors,
    is_bds_geo,
    satellite_position_clock,
)
from .fix import DOP, PoorGeometryWarning, PositionFix, dop, elevation_weights, solve_position
from .measurement import (
    GRADES,
    GpsGrade,
    Measurement,
    measure,
    pseudorange,
    random_constellation,
    sagnac_rotation,
    satellites_from_sky,
)
from .rinex import BroadcastEphemerides, PreciseOrbits, RinexObservations, read_rinex_nav, read_rinex_obs, read_sp3
from .spp import EpochData, PositionSolutions, load_solutions, prepare_epochs, single_point_positions

__all__ = [
    "C", "OMEGA_E", "GM", "WGS84_A", "WGS84_F", "GPS_ORBIT_RADIUS",
    "PoorGeometryWarning",
    "geodetic_to_ecef", "ecef_to_geodetic", "enu_matrix", "ecef_to_enu", "enu_to_ecef",
    "ecef_to_ned", "ned_to_ecef", "azimuth_elevation",
    "sagnac_rotation", "pseudorange", "DOP", "dop", "PositionFix", "solve_position", "elevation_weights",
    "satellites_from_sky", "random_constellation",
    "read_rinex_obs", "read_rinex_nav", "RinexObservations", "BroadcastEphemerides",
    "satellite_position_clock", "klobuchar", "klobuchar_bds", "saastamoinen", "is_bds_geo",
    "read_sp3", "PreciseOrbits", "broadcast_orbit_errors", "OrbitErrors", "FREQUENCIES", "DEFAULT_CODES",
    "SYSTEM_NAMES", "BDT_MINUS_GPST",
    "PositionSolutions", "load_solutions", "EpochData", "prepare_epochs", "single_point_positions",
    "PseudorangeCorrections", "pseudorange_corrections", "dgps_positions",
    "GpsGrade", "GRADES", "Measurement", "measure",
]

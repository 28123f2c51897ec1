r"""Three-axis magnetometer: error model, hard/soft-iron calibration, coverage, heading (lecture section 3).

The lecture's error model of the compass (subscript ``c``) is the accelerometer's,

.. math:: {}^b\mathbf m_m = \mathbf h_c(\Theta_c, {}^b\mathbf m'_m)
          = \mathbf T_c \mathbf K_c ({}^b\mathbf m'_m + \mathbf b'_c),

calibrated from the principle that, however the compass is placed, the field it
senses has the same magnitude; the lecture normalises it to one:

.. math:: \Theta_c^* = \arg\min_{\Theta_c} \sum_k
          \left(\lVert \mathbf h_c(\Theta_c, {}^b\mathbf m'_{m,k})\rVert - 1\right)^2 .

Near a vehicle the field is distorted. **Hard iron** (magnetised parts, the
field of steady currents) adds a constant vector: the offset ``b'_c``. **Soft
iron** (ferromagnetic material that the Earth's field magnetises) bends and
stretches it: a 3×3 matrix. Raw readings of a rotated sensor therefore lie on an
ellipsoid ``(m' − c)ᵀ M (m' − c) = 1`` with centre ``c = −b'_c``. Its
correction ``A`` (``A² = M`` up to scale) is symmetric positive definite: a
symmetric ``A`` is the form a norm can determine, because any ``Q A`` with
``Q`` orthogonal gives the same norms (the identifiability argument of the
accelerometer section, see :mod:`mcsensors.triaxial`). The models are

* ``"diagonal"``: ``T_c = I``, ``K_c = diag(s)``: 6 parameters (an axis-aligned ellipsoid);
* ``"lecture"``: the slides' 9 parameters; the three angles of ``T_c`` are
  invisible to the norm, so they are held at zero with an :class:`UnobservableWarning`;
* ``"sphere"``: hard iron only, ``K_c = s I``: 4 parameters (a flight stack's first stage);
* ``"ellipsoid"``: hard and soft iron, ``T_c K_c = A`` symmetric: 9 parameters,
  fitted in stages as the flight stacks do: a closed-form algebraic ellipsoid
  (Li and Griffiths, 2004), a sphere by Levenberg–Marquardt, then the full ellipsoid.

The measurement model is ``ᵇm_m = Rᵀ ᵉm + b_m + n_m`` with a random-walk bias
``ḃ_m = n_{b_m}`` and, on a multicopter, an interference that follows the motor
current. The tilt-compensated heading uses pitch and roll from the calibrated
accelerometer; the declination ``D`` turns the magnetic heading into the true one.

Conventions: samples are rows ``(N, 3)`` in the sensor's unit (counts, gauss,
µT); the calibrated field has norm ``target_norm`` (1 by default, as in the
lecture). Earth frame NED, body frame FRD, angles in radians.

The package's files (everything below is importable from ``mcsensors.magnetometer``):

* ``model.py``: the models, ``h_c``, ``ellipsoid_matrix``/``ellipsoid_params``, ``PARAM_NAMES``, ``MODELS``;
* ``coverage.py``: equal-area sphere sectors and ``coverage``;
* ``ellipsoid.py``: the closed-form ``fit_ellipsoid_algebraic``;
* ``fit.py``: ``calibrate``, ``check_quality``, ``MagCalibration``, ``Quality``, ``params_from_distortion``
  and the warnings;
* ``field.py``: the Earth's field, ``earth_field`` and the World Magnetic Model (``geomagnetic_field``);
* ``simulation.py``: ``field_directions``, ``simulate_raw``, the measurement model ``measure``, ``fit_current_gain``;
* ``heading.py``: ``tilt_compensate``, ``heading``, ``wrap_angle``;
* ``export.py``: PX4's and ArduPilot's parameters (``to_px4``, ``from_px4``, ``to_ardupilot``, ``from_ardupilot``);
* ``reference.py``: other tools' outputs on the course data (``reference.px4_lm_fit()``).

The functions ``coverage`` and ``heading`` have the names of their files, so
``mcsensors.magnetometer.coverage`` is the function; reach a file's private helpers
with ``from mcsensors.magnetometer.fit import _jacobian``.
"""

from .._compat import module_getattr
from ..triaxial import UnobservableWarning
from . import reference
from .coverage import coverage, sector_counts, sector_index, sphere_sectors
from .ellipsoid import AlgebraicEllipsoid, fit_ellipsoid_algebraic
from .export import from_ardupilot, from_px4, to_ardupilot, to_px4
from .field import (EARTH_FIELD_GA, EARTH_FIELD_UT, GeomagneticField, HorizontalFieldWarning, earth_field,
                    geomagnetic_field)
from .fit import (CalibrationQualityWarning, MagCalibration, PoorCoverageWarning, Quality, calibrate,
                  check_quality, params_from_distortion)
from .heading import heading, tilt_compensate, wrap_angle
from .model import MODELS, PARAM_NAMES, ellipsoid_matrix, ellipsoid_params, h_c
from .simulation import Measurement, field_directions, fit_current_gain, measure, simulate_raw

# Today's names (PX4_LM_FIT_QMC5883L moved to a data file: reached through __getattr__, with a
# warning, and left out of __all__ so that ``import *`` does not warn), plus the PX4 exporters.
__all__ = [
    "MODELS", "PARAM_NAMES", "EARTH_FIELD_GA", "EARTH_FIELD_UT",
    "MagCalibration", "Quality", "AlgebraicEllipsoid",
    "PoorCoverageWarning", "CalibrationQualityWarning", "UnobservableWarning",
    "h_c", "calibrate", "fit_ellipsoid_algebraic", "ellipsoid_matrix", "ellipsoid_params",
    "params_from_distortion",
    "sphere_sectors", "sector_index", "coverage", "sector_counts", "check_quality",
    "field_directions", "simulate_raw", "earth_field", "GeomagneticField", "geomagnetic_field",
    "HorizontalFieldWarning", "measure", "Measurement", "fit_current_gain",
    "tilt_compensate", "heading", "wrap_angle",
    "to_ardupilot", "from_ardupilot", "to_px4", "from_px4",
]

__getattr__ = module_getattr(__name__, {
    "PX4_LM_FIT_QMC5883L": ("mcsensors.magnetometer.reference.px4_lm_fit()", reference._px4_lm_fit_constant),
})

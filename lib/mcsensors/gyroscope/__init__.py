r"""Three-axis gyroscope: error model, calibration against gravity, start-up bias and simulation (section 2).

The lecture's error model relates the raw reading ``ω'_m`` to the calibrated
angular rate ``ω_m`` (rad/s, body frame FRD) by

.. math:: {}^b\mathbf\omega_m = \mathbf h_g(\Theta_g, {}^b\mathbf\omega'_m)
          = \mathbf T_g \mathbf K_g ({}^b\mathbf\omega'_m + \mathbf b'_g).

A gyroscope cannot be calibrated by a norm: at rest it measures (almost) zero.
The lecture's principle (Tedaldi, Pretto, Menegatti 2014) is that *integrating*
the calibrated rate between two still poses (imu_tk's RK4 step on the sample grid)
must turn the gravity direction measured by the calibrated accelerometer in the
first pose into the one measured in the second; ``calibration.py`` states the cost
and how it is minimised.

Models of ``T_g`` (``Θ_g`` always ends with ``s_x s_y s_z b'_x b'_y b'_z``):

* ``"full"`` (default, Tedaldi's and imu_tk's): six small angles,
  ``T_g = [[1, −γ_yz, γ_zy], [γ_xz, 1, −γ_zx], [−γ_xy, γ_yx, 1]]``. The gyro's
  axes are expressed in the accelerometer's frame, so besides the three
  non-orthogonalities, the rotation between the two triads is observable:
  gravity is a *vector* reference here, not a norm.
* ``"lecture"``: the slides' skew ``T_g`` with ``Δψ Δθ Δφ`` (a small rotation,
  orthogonal axes). Unlike the accelerometer's, these angles are observable.
* ``"diagonal"``: ``T_g = I``.

Measurement model used by estimators:

.. math:: {}^b\mathbf\omega_m = {}^b\mathbf\omega + \mathbf b_\omega + \mathbf n_\omega, \qquad
          \dot{\mathbf b}_\omega = \mathbf n_{b_\omega}.

Quaternions here are scalar first, ``q = (w, x, y, z)``, Hamilton product;
``q`` rotates body vectors into the reference frame, as ``R`` does.

The package, file by file (``from mcsensors import gyroscope`` gives all of it):

* ``model.py``: ``PARAM_NAMES``, :func:`param_names`, :func:`model_matrices`, :func:`h_g`, :func:`raw_from_rate`.
* ``quaternions.py``: :func:`quaternion_rk4_step`, :func:`integrate` and the vectorised kernels behind them.
* ``calibration.py``: :class:`GyroCalibration` and :func:`calibrate` (the residuals, their exact Jacobian).
* ``pipeline.py``: ``IMU_TK_XSENS``, :class:`ImuCalibration`, :func:`calibrate_imu` (static intervals,
  accelerometer, gyroscope).
* ``drift.py``: :class:`GravityDrift`, :func:`gravity_drift`.
* ``startup.py``: :class:`StartupBias`, :func:`startup_bias`.
* ``simulation.py``: :class:`Measurement`, :func:`measure`, :class:`ImuSession`, :func:`simulate_session`.
* ``export.py``: imu_tk (:func:`to_imu_tk`, :func:`from_imu_tk`), PX4 (:func:`to_px4`, :func:`from_px4`)
  and ArduPilot (:func:`to_ardupilot`, :func:`from_ardupilot`) parameters.
* ``reference.py``: :func:`~mcsensors.gyroscope.reference.imu_tk_xsens_output`, imu_tk's own output
  on its Xsens demo (``data/imu/imu_tk_xsens/imu_tk_reference.json``; ``IMU_TK_XSENS_OUTPUT`` until
  this release).
"""

from __future__ import annotations

from .._compat import module_getattr
from .calibration import GyroCalibration, calibrate
from .drift import GravityDrift, gravity_drift
from .export import from_ardupilot, from_imu_tk, from_px4, to_ardupilot, to_imu_tk, to_px4
from .model import PARAM_NAMES, h_g, model_matrices, param_names, raw_from_rate
from .pipeline import IMU_TK_XSENS, ImuCalibration, calibrate_imu
from .quaternions import integrate, quaternion_rk4_step
from .reference import _old_layout
from .simulation import ImuSession, Measurement, measure, simulate_session
from .startup import StartupBias, startup_bias

__all__ = [
    "PARAM_NAMES", "model_matrices", "param_names", "h_g", "raw_from_rate",
    "quaternion_rk4_step", "integrate", "gravity_drift", "GravityDrift",
    "GyroCalibration", "calibrate", "ImuCalibration", "calibrate_imu",
    "StartupBias", "startup_bias", "Measurement", "measure",
    "ImuSession", "simulate_session", "to_imu_tk", "from_imu_tk",
    "to_px4", "from_px4", "to_ardupilot", "from_ardupilot",
    "IMU_TK_XSENS", "IMU_TK_XSENS_OUTPUT",
]

# The tool's output moved to a data file with its provenance; the old constant still reads it.
__getattr__ = module_getattr(__name__, {
    "IMU_TK_XSENS_OUTPUT": ("mcsensors.gyroscope.reference.imu_tk_xsens_output()", _old_layout),
})

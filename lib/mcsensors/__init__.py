"""mcsensors: sensor calibration and measurement models (Lecture 7 of *Multicopter Design and Control*).

Where each section of the lecture lives (lecture notebook → modules). Nothing is imported eagerly:
``import mcsensors.accelerometer`` loads only what that section needs.

=====================  ==========================================================================
section                modules
=====================  ==========================================================================
01 accelerometer       ``accelerometer`` (model ``h_a``, calibration, simulation, exports),
                       ``triaxial`` (the norm fit every 3-axis sensor shares), ``sixpos`` (six-face
                       calibration as flight stacks do it), ``static`` (static intervals),
                       ``dorveaux`` (iterative calibration without a model of the motion)
02 gyroscope           ``gyroscope/`` (model ``h_g``, quaternion integration, calibration against
                       the accelerometer, the imu_tk pipeline, start-up bias, drift), ``noise``
                       (Allan deviation and noise models)
03 magnetometer        ``magnetometer/`` (model ``h_c``, ellipsoid fits, coverage, quality, field
                       model, heading, exports)
04 ultrasonic          ``ultrasonic`` (speed of sound, tilt, outliers, range calibration)
05 barometer           ``barometer`` (standard atmosphere, height errors, offset and drift)
06 laser               ``laser`` (2-D scans, line fits)
07 GNSS                ``gnss/`` (coordinates, RINEX, ephemeris, atmosphere, the pseudorange fix,
                       single-point and differential positioning, simulated measurements)
08 camera              ``camera`` (pinhole model, distortion, Zhang's calibration), ``widgets``
09 homework / summary  ``thermal`` (temperature compensation) with the modules above
shared                 ``rotation``, ``optimize`` (the lecture's LM and ``solve``), ``results``
                       (``FitResult``), ``validation``, ``constants``, ``export`` (PX4/ArduPilot
                       names), ``plotting``, ``datasets`` (the recordings in ``data/``),
                       ``mavlink`` (DataFlash and MAVLink logs)
course helpers         ``grading`` (test-cell helpers), ``check`` (the check button), ``lab`` and
                       ``workspace`` (setting up JupyterLab and the students' work folder)
=====================  ==========================================================================

The instructors' tools (releasing and grading assignments, the sandbox) are a separate package,
``mcsensors_instructor``, which is not part of the students' edition.
"""

__version__ = "0.1.0"

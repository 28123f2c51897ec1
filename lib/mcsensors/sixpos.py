"""The six-position accelerometer calibration of ground-control software.

ArduPilot (Mission Planner's "Calibrate Accel") and PX4 (QGroundControl's
"Accelerometer" calibration) ask the user to rest the vehicle on each of its six
faces in turn: level, on its left side, on its right side, nose down, nose up
and upside down (on its back). In each pose a still accelerometer measures
gravity along one body axis, pointing up, so with the lecture's diagonal model
``a_m = K (a'_m + b')`` every axis ``i`` is seen once reading ``+g`` ("up") and
once ``−g`` ("down"):

.. math:: s_i (u_i + b'_i) = g, \\qquad s_i (d_i + b'_i) = -g
          \\quad\\Longrightarrow\\quad
          b'_i = -\\frac{u_i + d_i}{2}, \\qquad s_i = \\frac{2g}{u_i - d_i}.

That closed form is then refined by Levenberg–Marquardt on the lecture's norm
cost (:func:`mcsensors.accelerometer.calibrate`), which also absorbs poses that
are not exactly level, and the result is accepted only if it fits (the RMS norm
residual, ``fitness``, at most ``max_fitness = √0.1 ≈ 0.316`` m/s², ArduPilot's
threshold of 0.1 (m/s²)² on the mean square) and its parameters are plausible
(ArduPilot's ``accept_result``: every ``|b'_i| ≤ g`` and ``0.8 ≤ s_i ≤ 1.2``).

Readings are in m/s², as an autopilot's IMU driver gives them (nominal scale,
not yet calibrated), body frame FRD: a level vehicle at rest reads about
``(0, 0, −g)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import accelerometer
from ._compat import deprecated_alias, keyword_only, warn_deprecated
from .constants import G
from .results import ShortRepr
from .triaxial import TriaxialCalibration, check_samples

__all__ = ["FACES", "SixPositionCalibration", "SixPositionResult", "face_down"]

#: The six faces, in the order Mission Planner asks for them.
FACES = ("level", "left side", "right side", "nose down", "nose up", "upside down")

# face -> (axis, sign of the reading g on that axis). FRD body frame: the
# reading is the specific force, which points *up*.
_FACE_AXIS = {
    "level": (2, -1),        # z (down) points down: reads (0, 0, −g)
    "upside down": (2, +1),  # on its back: (0, 0, +g)
    "nose down": (0, -1),    # x (forward) points down: (−g, 0, 0)
    "nose up": (0, +1),      # (+g, 0, 0)
    "left side": (1, +1),    # left side down, y (right) points up: (0, +g, 0)
    "right side": (1, -1),   # right side down: (0, −g, 0)
}
_AXIS_FACE = {v: k for k, v in _FACE_AXIS.items()}

#: Default ``max_fitness`` (m/s², RMS): ArduPilot's ``ACCEL_CAL_TOLERANCE`` 0.1 (m/s²)² on the mean square.
MAX_FITNESS = math.sqrt(0.1)


@keyword_only(1)
def face_down(mean, *, g: float = G, tol: float = 5.0) -> str:
    """Which face of the vehicle is down, from a still mean reading.

    The axis with the largest reading must be within ``tol`` of ``±g`` and the
    other two within ``tol`` of zero (PX4's and ArduPilot's orientation
    detection use the same 5 m/s² tolerance). With ``g = 9.8`` this accepts
    tilts up to about 30° from a face.

    ==================  =================  ==================
    reading ≈           label              face down
    ==================  =================  ==================
    ``( 0,  0, −g)``    ``"level"``        bottom
    ``( 0,  0, +g)``    ``"upside down"``  top (on its back)
    ``(−g,  0,  0)``    ``"nose down"``    front
    ``(+g,  0,  0)``    ``"nose up"``      rear
    ``( 0, +g,  0)``    ``"left side"``    left
    ``( 0, −g,  0)``    ``"right side"``   right
    ==================  =================  ==================

    Parameters
    ----------
    mean : array_like, shape (3,)
        Mean specific force of a still pose (m/s², FRD body frame).
    g : float, default 9.8
    tol : float, default 5.0
        Tolerance (m/s²) on every axis.

    Returns
    -------
    str
        One of :data:`FACES`.

    Raises
    ------
    ValueError
        If the reading is not close to ``±g`` on one axis and zero on the
        others: the vehicle is not resting on a face.

    Examples
    --------
    >>> face_down([0.1, -0.2, -9.7])
    'level'
    >>> face_down([0.3, 9.9, 0.5])
    'left side'
    """
    m = np.asarray(mean, dtype=float)
    if m.shape != (3,) or not np.isfinite(m).all():
        raise ValueError(f"mean must be three finite numbers (x, y, z) in m/s², got {mean!r}")
    if not (np.isfinite(g) and g > 0 and np.isfinite(tol) and tol > 0):
        raise ValueError(f"g and tol must be positive numbers, got g={g!r}, tol={tol!r}")
    i = int(np.argmax(np.abs(m)))
    others = np.delete(np.abs(m), i)
    if abs(abs(m[i]) - g) >= tol or np.any(others >= tol):
        raise ValueError(
            f"the mean reading ({m[0]:.2f}, {m[1]:.2f}, {m[2]:.2f}) m/s² is not within {tol:g} m/s² of "
            f"±{g:g} on one axis and of 0 on the other two: the vehicle is not resting on a face. "
            "Put it flat on one of its six faces and hold it still"
        )
    return _AXIS_FACE[(i, 1 if m[i] > 0 else -1)]


@dataclass(repr=False)
class SixPositionResult(ShortRepr):
    """Outcome of :meth:`SixPositionCalibration.solve`.

    Attributes
    ----------
    passed : bool
        Whether the calibration was accepted.
    message : str
        Why not, in sentences a user can act on; ``""`` when ``passed``.
    calibration : TriaxialCalibration or None
        Levenberg–Marquardt refinement (diagonal model), started at the closed form.
    closed_form : ndarray or None, shape (6,)
        ``[s_x s_y s_z b'_x b'_y b'_z]`` from the up/down readings of each axis.
    fitness : float
        RMS norm residual ``√(mean_k (‖K (a'_k + b')‖ − g)²)`` over every sample
        of the six poses, m/s² (ArduPilot's meaning, the same as the
        magnetometer's); ``nan`` if no fit was made.
    max_fitness : float
        The largest accepted ``fitness`` (m/s²).
    faces : tuple of str
        The faces of the recorded poses, in order.

    ``ok``, ``reason`` and ``threshold`` (the mean-square threshold, ``max_fitness²``)
    are the deprecated spellings.
    """

    passed: bool
    message: str
    calibration: TriaxialCalibration | None = None
    closed_form: np.ndarray | None = None
    fitness: float = float("nan")
    max_fitness: float = MAX_FITNESS
    faces: tuple = ()

    ok = deprecated_alias("ok", "passed")
    reason = deprecated_alias("reason", "message")

    @property
    def threshold(self) -> float:
        """Deprecated: the old mean-square threshold, ``max_fitness²`` ((m/s²)²)."""
        warn_deprecated("SixPositionResult.threshold (a mean square)",
                        "SixPositionResult.max_fitness (an RMS, m/s²)")
        return self.max_fitness ** 2


@dataclass
class _Pose:
    face: str
    mean: np.ndarray
    samples: np.ndarray = field(repr=False)


class SixPositionCalibration:
    """Collect six still poses, one per face, and calibrate offsets and scales.

    Parameters
    ----------
    g : float, default 9.8
        Local gravity (m/s²).
    max_std : float, default 0.25
        Largest per-axis standard deviation (m/s²) of a pose's samples for it to
        count as still (PX4's still threshold is 0.25 m/s², on a smoothed signal).
    min_angle : float, default π/4
        Smallest angle (rad) between the mean readings of two poses; a pose
        closer than that to a recorded one is refused.
    max_fitness : float, default √0.1 ≈ 0.316
        Largest accepted fitness, the RMS norm residual in m/s² (ArduPilot's
        ``ACCEL_CAL_TOLERANCE``, 0.1 (m/s²)² on the mean square).
    face_tol : float, default 5.0
        Tolerance of :func:`face_down` (m/s²).
    scale_range : (float, float), default (0.8, 1.2)
        Accepted range of every scale factor (ArduPilot's ``accept_result``).
    max_offset : float, optional
        Largest accepted ``|b'_i|`` (m/s²); default ``g`` (ArduPilot).
    fitness_threshold : float, optional
        Deprecated: the same threshold as a mean square, (m/s²)²; it sets
        ``max_fitness = √fitness_threshold``.

    Notes
    -----
    ArduPilot averages each pose and fits the six means; with six means and six
    parameters that fit interpolates, so its fitness is near zero whenever the
    iteration converges. Here the fit and the fitness use every sample, so the
    fitness also measures how still each pose was (noise and drift within a
    pose). Neither can detect a pose that is steadily wrong (pressed, or
    accelerating), since six parameters absorb any six means: only the range
    check on the parameters catches gross cases. A tilted pose, by contrast, is
    harmless after the refinement: the norm does not depend on the orientation. Twelve or more poses (the
    multi-position method, :mod:`mcsensors.static`) leave residuals that can.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> truth = [1.02, 0.98, 1.01, 0.1, -0.2, 0.05]
    >>> cal = SixPositionCalibration()
    >>> for face in FACES:
    ...     axis, sign = _FACE_AXIS[face]
    ...     u = np.zeros((1, 3)); u[0, axis] = sign
    ...     raw = accelerometer.simulate_static_poses(truth, n_poses=1, samples_per_pose=200,
    ...                                               noise_std=0.02, directions=u, rng=rng)
    ...     _ = cal.add_pose(raw)
    >>> res = cal.solve()
    >>> res.passed, np.round(res.calibration.params, 2)
    (True, array([ 1.02,  0.98,  1.01,  0.1 , -0.2 ,  0.05]))
    >>> bool(res.fitness < res.max_fitness)
    True
    """

    @keyword_only(1)
    def __init__(self, *, g: float = G, max_std: float = 0.25,
                 min_angle: float = np.pi / 4, max_fitness: float = MAX_FITNESS,
                 face_tol: float = 5.0, scale_range=(0.8, 1.2), max_offset: float | None = None,
                 fitness_threshold: float | None = None):
        if fitness_threshold is not None:
            warn_deprecated("SixPositionCalibration(fitness_threshold=) (a mean square, (m/s²)²)",
                            "SixPositionCalibration(max_fitness=) (an RMS, m/s²; "
                            "max_fitness = sqrt(fitness_threshold))")
            if max_fitness != MAX_FITNESS:
                raise TypeError("SixPositionCalibration() got both fitness_threshold= (deprecated) "
                                "and max_fitness=: pass only max_fitness=")
        for name, v in (("g", g), ("max_std", max_std), ("min_angle", min_angle),
                        ("fitness_threshold", 0.1 if fitness_threshold is None else fitness_threshold),
                        ("max_fitness", max_fitness), ("face_tol", face_tol)):
            if not (isinstance(v, (int, float, np.floating, np.integer)) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        lo, hi = (float(v) for v in scale_range)
        if not 0 < lo < hi:
            raise ValueError(f"scale_range must be (low, high) with 0 < low < high, got {scale_range!r}")
        self.g = float(g)
        self.max_std = float(max_std)
        self.min_angle = float(min_angle)
        self.max_fitness = float(max_fitness if fitness_threshold is None else math.sqrt(fitness_threshold))
        self.face_tol = float(face_tol)
        self.scale_range = (lo, hi)
        self.max_offset = self.g if max_offset is None else float(max_offset)
        self._poses: list[_Pose] = []

    @property
    def fitness_threshold(self) -> float:
        """Deprecated: ``max_fitness²``, the threshold as a mean square ((m/s²)²)."""
        warn_deprecated("SixPositionCalibration.fitness_threshold (a mean square)",
                        "SixPositionCalibration.max_fitness (an RMS, m/s²)")
        return self.max_fitness ** 2

    # --- recording ---------------------------------------------------------------
    @property
    def faces(self) -> tuple:
        """Faces of the recorded poses, in order."""
        return tuple(p.face for p in self._poses)

    @property
    def means(self) -> np.ndarray:
        """Mean reading of every recorded pose, shape ``(n_poses, 3)``."""
        return np.array([p.mean for p in self._poses]).reshape(-1, 3)

    @property
    def missing(self) -> tuple:
        """Faces not yet recorded, in :data:`FACES` order."""
        return tuple(f for f in FACES if f not in self.faces)

    def __len__(self) -> int:
        return len(self._poses)

    def add_pose(self, samples) -> str:
        """Record one still pose and return the face it rests on.

        Parameters
        ----------
        samples : array_like, shape (N, 3)
            Readings (m/s²) while the vehicle rests still on one face, N ≥ 2.

        Returns
        -------
        str
            The face, as :func:`face_down` names it.

        Raises
        ------
        ValueError
            If the samples are not still (a per-axis std above ``max_std``), if
            the pose is closer than ``min_angle`` to an already recorded one
            (the message names it), or if the vehicle is not resting on a face.
        """
        x = check_samples(samples, "samples", min_rows=2)
        std = x.std(axis=0, ddof=1)
        if np.any(std > self.max_std):
            axes = ", ".join(f"{a} {s:.3g}" for a, s in zip("xyz", std) if s > self.max_std)
            raise ValueError(
                f"the vehicle was not still during this pose: standard deviation ({axes}) m/s² "
                f"exceeds max_std = {self.max_std:g} m/s². Hold it still (motors off, on a firm "
                "surface) and record the pose again"
            )
        m = x.mean(axis=0)
        for i, p in enumerate(self._poses):
            c = float(m @ p.mean) / (np.linalg.norm(m) * np.linalg.norm(p.mean))
            ang = float(np.arccos(np.clip(c, -1.0, 1.0)))
            if ang < self.min_angle:
                todo = ", ".join(self.missing) or "none"
                raise ValueError(
                    f"this pose is only {np.degrees(ang):.1f} degrees from pose {i + 1} ('{p.face}') "
                    f"already recorded (at least {np.degrees(self.min_angle):.0f} are needed): turn the "
                    f"vehicle onto another face (still missing: {todo})"
                )
        face = face_down(m, g=self.g, tol=self.face_tol)
        self._poses.append(_Pose(face=face, mean=m, samples=x))
        return face

    def remove_pose(self, face: str) -> None:
        """Forget every recorded pose on ``face`` (to record it again)."""
        if face not in _FACE_AXIS:
            raise ValueError(f"unknown face {face!r}: choose one of {', '.join(map(repr, FACES))}")
        if face not in self.faces:
            raise ValueError(f"no pose on {face!r} is recorded (recorded: {', '.join(self.faces) or 'none'})")
        self._poses = [p for p in self._poses if p.face != face]

    # --- solving -----------------------------------------------------------------
    def closed_form(self) -> np.ndarray:
        """``[s_x s_y s_z b'_x b'_y b'_z]`` from the up and down pose of each axis.

        ``b'_i = −(u_i + d_i)/2`` and ``s_i = 2g/(u_i − d_i)``, where ``u_i`` and
        ``d_i`` are the axis-``i`` readings of the poses in which that axis
        reads ``+g`` and ``−g``.

        Raises
        ------
        ValueError
            If a face is missing or recorded twice.
        """
        counts = {f: self.faces.count(f) for f in FACES}
        if any(c != 1 for c in counts.values()):
            raise ValueError(self._pose_problem() or "every face must be recorded exactly once")
        by_face = {p.face: p.mean for p in self._poses}
        s, b = np.empty(3), np.empty(3)
        for i in range(3):
            up = by_face[_AXIS_FACE[(i, +1)]][i]
            down = by_face[_AXIS_FACE[(i, -1)]][i]
            s[i] = 2.0 * self.g / (up - down)
            b[i] = -(up + down) / 2.0
        return np.r_[s, b]

    def _pose_problem(self) -> str:
        """A sentence on missing or repeated faces, ``""`` if each face is there once."""
        parts = []
        n = len(self._poses)
        if self.missing:
            parts.append(
                f"{n} of the six poses recorded; missing: {', '.join(self.missing)}"
            )
        twice = [f for f in FACES if self.faces.count(f) > 1]
        if twice:
            parts.append(
                "recorded more than once: " + ", ".join(f"{f} ({self.faces.count(f)} times)" for f in twice)
                + " (remove_pose(face) and record the missing faces instead)"
            )
        return "; ".join(parts)

    def solve(self) -> SixPositionResult:
        """Calibrate from the six poses, and check the result.

        Returns
        -------
        SixPositionResult
            ``passed`` is false, with a ``message``, when a face is missing or
            repeated, the fit fails, the fitness exceeds ``max_fitness``,
            or a parameter is out of range.
        """
        faces = self.faces
        problem = self._pose_problem()
        if problem:
            return SixPositionResult(passed=False, message=problem[0].upper() + problem[1:] + ".",
                                     max_fitness=self.max_fitness, faces=faces)
        x0 = self.closed_form()
        samples = np.concatenate([p.samples for p in self._poses])
        try:
            cal = accelerometer.calibrate(samples, g=self.g, model="diagonal", x0=x0)
        except ValueError as err:
            return SixPositionResult(passed=False, message=f"The fit failed: {err}.", closed_form=x0,
                                     max_fitness=self.max_fitness, faces=faces)
        fitness = math.sqrt(float(cal.cost_after) / len(cal.residuals))
        reasons = []
        if not fitness <= self.max_fitness:
            reasons.append(
                f"The fitness (RMS norm residual) {fitness:.3g} m/s² exceeds max_fitness {self.max_fitness:.3g} "
                "m/s²: the readings scatter too much about g, so the vehicle moved or vibrated "
                "during a pose; record the poses again, holding the vehicle still."
            )
        s, b = cal.params[:3], cal.params[3:]
        lo, hi = self.scale_range
        bad_s = [f"s_{a} = {v:.3g}" for a, v in zip("xyz", s) if not lo <= v <= hi]
        bad_b = [f"b'_{a} = {v:.3g} m/s²" for a, v in zip("xyz", b) if not abs(v) <= self.max_offset]
        if bad_s or bad_b:
            what = []
            if bad_s:
                what.append(f"{', '.join(bad_s)} outside [{lo:g}, {hi:g}]")
            if bad_b:
                what.append(f"{', '.join(bad_b)} larger than {self.max_offset:g} m/s² in magnitude")
            reasons.append(
                f"The parameters are implausible ({'; '.join(what)}): a pose was probably disturbed "
                "(the vehicle pressed, or still moving) or the readings are not in m/s²; check "
                "the poses and record again."
            )
        return SixPositionResult(passed=not reasons, message=" ".join(reasons), calibration=cal,
                                 closed_form=x0, fitness=fitness, max_fitness=self.max_fitness,
                                 faces=faces)

"""Where the course's real data live, and loaders for them.

All data ship with the repository in ``data/`` (nothing is downloaded at run
time). Each dataset folder keeps its ``SOURCE.md`` (provenance, units, rates)
and its license; ``data/SHA256SUMS`` records a checksum for every file.

The folder is found next to the installed (editable) package, or wherever the
environment variable ``MCSENSORS_DATA`` points.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["data_dir", "path", "verify_checksums", "load_imu_tk_xsens", "ImuRecording"]

_ENV = "MCSENSORS_DATA"


def data_dir() -> Path:
    """The ``data/`` folder of the course.

    Raises
    ------
    FileNotFoundError
        If it cannot be found, with what to do about it.

    Examples
    --------
    >>> (data_dir() / "SHA256SUMS").is_file()
    True
    """
    env = os.environ.get(_ENV)
    candidates = [Path(env)] if env else []
    # lib/mcsensors/datasets.py -> repository root / data
    candidates.append(Path(__file__).resolve().parents[2] / "data")
    for c in candidates:
        if (c / "SHA256SUMS").is_file():
            return c
    tried = ", ".join(str(c) for c in candidates)
    raise FileNotFoundError(
        f"the course data folder was not found (looked in: {tried}). Install the library "
        "from a clone of the repository with `make lab` (an editable install keeps data/ "
        f"beside it), or set {_ENV} to the folder that holds SHA256SUMS."
    )


def path(*parts: str) -> Path:
    """Path of a file or folder inside ``data/``, checked to exist.

    Examples
    --------
    >>> path("imu", "imu_tk_xsens", "SOURCE.md").name
    'SOURCE.md'
    """
    p = data_dir().joinpath(*parts)
    if not p.exists():
        raise FileNotFoundError(f"{p} is not in the course data; see {data_dir() / 'README.md'}")
    return p


def _sha256(p: Path) -> str:
    with open(p, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def verify_checksums() -> dict[str, str]:
    """Check every file listed in ``data/SHA256SUMS``.

    Returns
    -------
    dict
        ``{relative path: problem}`` for every file that is missing or differs;
        empty when all is well.
    """
    root = data_dir()
    problems = {}
    for line in (root / "SHA256SUMS").read_text().splitlines():
        if not line.strip():
            continue
        digest, name = line.split(maxsplit=1)
        name = name.lstrip("*").removeprefix("./")
        f = root / name
        if not f.is_file():
            problems[name] = "missing"
        elif _sha256(f) != digest:
            problems[name] = "checksum differs"
    return problems


@dataclass
class ImuRecording:
    """A three-axis recording: time stamps ``t`` (s, shape ``(N,)``) and samples ``(N, 3)``.

    ``temp_c`` (°C, shape ``(N,)``) and ``mag`` ``(N, 3)`` when the source has them.
    """

    t: np.ndarray
    acc: np.ndarray
    gyro: np.ndarray
    source: Path
    temp_c: np.ndarray | None = None
    mag: np.ndarray | None = None


def load_imu_tk_xsens() -> ImuRecording:
    """The imu_tk Xsens multi-position recording (Tedaldi et al. 2014), raw counts.

    100 Hz, 51 175 samples: about 50 s still, then some 37 static poses joined
    by rotations. Accelerometer and gyroscope are raw 16-bit ADC counts (mid
    scale about 32768); see ``data/imu/imu_tk_xsens/SOURCE.md``.

    Examples
    --------
    >>> rec = load_imu_tk_xsens()
    >>> rec.acc.shape, round(float(rec.t[1] - rec.t[0]), 3)
    ((51175, 3), 0.01)
    """
    folder = path("imu", "imu_tk_xsens")
    acc = np.loadtxt(folder / "xsens_acc.mat")
    gyro = np.loadtxt(folder / "xsens_gyro.mat")
    if acc.shape != gyro.shape or not np.array_equal(acc[:, 0], gyro[:, 0]):
        raise ValueError("xsens_acc.mat and xsens_gyro.mat do not share time stamps")
    return ImuRecording(t=acc[:, 0], acc=acc[:, 1:4], gyro=gyro[:, 1:4], source=folder)


# ---- GNSS (section 7, GPS) ------------------------------------------------------------------

@dataclass
class GnssDataset:
    """Paths of a two-station RINEX 2 data set and the stations' reference positions.

    ``obs[station]``, ``nav[station]``: observation and navigation files;
    ``reference_positions[station]``: ECEF position (m) from the header
    (APPROX POSITION XYZ), good to about a metre; ``rtklib[station, options]``:
    RTKLIB's own single-point solutions of the same files (:class:`RtklibSolution`),
    ``options`` ``"klobuchar_saastamoinen"`` or ``"no_atmosphere"``.
    """

    stations: tuple
    obs: dict
    nav: dict
    reference_positions: dict
    source: Path
    rtklib: dict


@dataclass
class RtklibSolution:
    """Epochs solved by RTKLIB's ``rnx2rtkp``: ``times`` (GPS seconds of the week), ``positions`` (M, 3) ECEF (m)."""

    times: np.ndarray
    positions: np.ndarray
    n_sats: np.ndarray
    reference_position: np.ndarray
    path: Path

    def errors_3d(self) -> np.ndarray:
        """3-D distance of each fix from the header position (m), as ``PositionSolutions.errors_3d``."""
        return np.linalg.norm(self.positions - self.reference_position, axis=1)


def _read_rtklib_pos(p: Path, reference_position) -> RtklibSolution:
    """An RTKLIB ``.pos`` file in ``xyz`` format with GPST time stamps."""
    from .gnss._rinex import _seconds_ns, gps_week_tow

    times, rows = [], []
    for line in p.read_text().splitlines():
        if line.startswith("%") or not line.strip():
            continue
        date, clock, x, y, z, _q, ns = line.split()[:7]
        hour, minute, sec = clock.split(":")
        times.append(gps_week_tow(*(int(v) for v in date.split("/")), int(hour), int(minute), _seconds_ns(sec))[1])
        rows.append((float(x), float(y), float(z), int(ns)))
    a = np.array(rows)
    return RtklibSolution(times=np.array(times), positions=a[:, :3], n_sats=a[:, 3].astype(int),
                          reference_position=reference_position, path=p)


def load_geonet_2005() -> GnssDataset:
    """Two GEONET GPS stations 3.3 km apart, 2005-04-02 00:00–00:59:30 GPST, 30 s (RTKLIB test data).

    RINEX 2.10 observation files (L1 C1 L2 P2, Trimble 5700) and the day's
    broadcast ephemerides with Klobuchar coefficients, stations 0759 and 3040;
    see ``data/gnss/geonet_2005/SOURCE.md``. Read them with
    :func:`mcsensors.gnss.read_rinex_obs` and :func:`mcsensors.gnss.read_rinex_nav`.

    Examples
    --------
    >>> ds = load_geonet_2005()
    >>> ds.stations, ds.obs["0759"].name, ds.reference_positions["3040"].round(1).tolist()
    (('0759', '3040'), '07590920.05o', [-3978242.4, 3382841.2, 3649902.8])
    >>> rtk = ds.rtklib["0759", "klobuchar_saastamoinen"]        # RTKLIB's own fixes
    >>> len(rtk.times), round(float(np.median(rtk.errors_3d())), 3)
    (115, 0.656)
    """
    folder = path("gnss", "geonet_2005")
    stations = ("0759", "3040")
    obs = {s: folder / f"{s}0920.05o" for s in stations}
    nav = {s: folder / f"{s}0920.05n" for s in stations}
    for p in (*obs.values(), *nav.values()):
        if not p.is_file():
            raise FileNotFoundError(f"{p} is missing from the course data; see {folder / 'SOURCE.md'}")
    ref = {}
    for s, p in obs.items():
        for line in p.read_text().splitlines():
            if line[60:].strip() == "APPROX POSITION XYZ":
                ref[s] = np.array([float(line[k:k + 14]) for k in (0, 14, 28)])
                break
            if line[60:].strip() == "END OF HEADER":
                raise ValueError(f"{p} has no APPROX POSITION XYZ in its header")
    rtklib = {(s, o): _read_rtklib_pos(folder / "rtklib" / f"{s}_{o}.pos", ref[s])
              for s in stations for o in ("klobuchar_saastamoinen", "no_atmosphere")}
    return GnssDataset(stations=stations, obs=obs, nav=nav, reference_positions=ref, source=folder, rtklib=rtklib)


@dataclass
class MultiGnssDataset:
    """One IGS station's RINEX 3 hour with the day's mixed navigation file and the IGS final orbits.

    ``obs``, ``nav``, ``sp3``: paths; ``header_position``: APPROX POSITION XYZ (ECEF, m) of
    the marker, approximate (it may differ from the IGS solution by a metre or two; no
    SINEX solution ships with the data); ``reference_position``: the same, the reference
    the course and RTKLIB's figures are compared with; ``antenna_delta_h``: the antenna
    reference point's height above the marker (m); ``arp_position``: the header position
    raised by it along the local up (where a code fix would be, were the header exact);
    ``rtklib[systems]``: RTKLIB's ``rnx2rtkp`` fixes for ``"G"``, ``"C"``, ``"GC"``, ``"GE"``, ``"GEC"``;
    ``fixes[systems]``: the course's own, :func:`mcsensors.gnss.single_point_positions` with its default
    options, stored in ``mcsensors/`` by ``tools/tlse_fixes.py`` (:class:`mcsensors.gnss.PositionSolutions`).
    """

    station: str
    obs: Path
    nav: Path
    sp3: Path
    header_position: np.ndarray
    antenna_delta_h: float
    reference_position: np.ndarray
    arp_position: np.ndarray
    source: Path
    rtklib: dict
    fixes: dict = field(default_factory=dict)


#: Where the course's own fixes of TLSE are stored, inside the data set's folder.
TLSE_FIXES_DIR = "mcsensors"


def load_tlse_2022() -> MultiGnssDataset:
    """IGS station TLSE (Toulouse), 2022-01-01 00:00–00:59:30 GPST, 30 s: GPS, BeiDou, Galileo, GLONASS.

    RINEX 3.05 mixed observations (gzip), the day's RINEX 3.05 mixed broadcast
    navigation file (zip) and IGS final GPS orbits and clocks (SP3-c, 15 min);
    see ``data/gnss/tlse_2022_multignss/SOURCE.md``. Read them with
    :func:`mcsensors.gnss.read_rinex_obs`, :func:`mcsensors.gnss.read_rinex_nav` and
    :func:`mcsensors.gnss.read_sp3`.

    Examples
    --------
    >>> ds = load_tlse_2022()
    >>> ds.station, ds.obs.name, ds.header_position.round(1).tolist()
    ('TLSE', 'TLSE00FRA_R_20220010000_01H_30S_MO.rnx.gz', [4627853.3, 119640.2, 4372995.2])
    >>> sorted(ds.rtklib) == sorted(ds.fixes) == ['C', 'G', 'GC', 'GE', 'GEC']
    True
    """
    folder = path("gnss", "tlse_2022_multignss")
    obs = folder / "TLSE00FRA_R_20220010000_01H_30S_MO.rnx.gz"
    nav = folder / "BRDC00IGS_R_20220010000_01D_MN.zip"
    sp3 = folder / "igs21906.sp3"
    for p in (obs, nav, sp3):
        if not p.is_file():
            raise FileNotFoundError(f"{p} is missing from the course data; see {folder / 'SOURCE.md'}")
    head = {"APPROX POSITION XYZ": None, "ANTENNA: DELTA H/E/N": None}
    import gzip

    with gzip.open(obs, "rt") as f:
        for line in f:
            label = line[60:].strip()
            if label in head:
                head[label] = np.array([float(line[k:k + 14]) for k in (0, 14, 28)])
            if label == "END OF HEADER":
                break
    xyz = head["APPROX POSITION XYZ"]
    dh = float(head["ANTENNA: DELTA H/E/N"][0])
    lat, lon = np.arctan2(xyz[2], np.hypot(xyz[0], xyz[1]) * (1 - 0.00669437999014)), np.arctan2(xyz[1], xyz[0])
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    ref = xyz.copy()
    rtk_dir = folder / "rtklib"
    rtklib = {}
    if rtk_dir.is_dir():
        for p in sorted(rtk_dir.glob("tlse_*.pos")):
            rtklib[p.stem.removeprefix("tlse_")] = _read_rtklib_pos(p, ref)
    from .gnss import load_solutions

    fixes = {p.stem.removeprefix("spp_"): load_solutions(p) for p in sorted((folder / TLSE_FIXES_DIR).glob("spp_*.npz"))}
    return MultiGnssDataset(station="TLSE", obs=obs, nav=nav, sp3=sp3, header_position=xyz, antenna_delta_h=dh,
                            reference_position=ref, arp_position=xyz + dh * up, source=folder, rtklib=rtklib,
                            fixes=fixes)


__all__ += ["GnssDataset", "RtklibSolution", "load_geonet_2005", "MultiGnssDataset", "load_tlse_2022",
            "TLSE_FIXES_DIR"]


# ---- camera (section 8) --------------------------------------------------------------------

@dataclass
class ChessboardImages:
    """A set of chessboard views of one camera, and a published calibration of it.

    ``paths`` are the image files in name order; ``reference`` holds OpenCV's own
    result as stored beside them: ``K`` (3×3), ``dist`` (``[k1, k2, p1, p2, k3]``),
    ``rms`` and ``per_view_rms`` (pixels), ``rvecs`` and ``tvecs`` (per view),
    ``image_size`` (width, height), ``flags`` (OpenCV calibration flags).
    """

    paths: list
    pattern_size: tuple
    square_size: float
    image_size: tuple
    reference: dict
    source: Path

    @property
    def names(self) -> list:
        return [p.name for p in self.paths]


def load_opencv_left_9x6() -> ChessboardImages:
    """OpenCV's sample chessboard views ``left01..left14`` (no ``left10``), with OpenCV's calibration.

    13 grayscale JPEGs, 640×480, a board of 9×6 inner corners with 25 mm
    squares; ``left_intrinsics.yml`` is OpenCV's own 13-view result (flags 2,
    ``CALIB_FIX_ASPECT_RATIO``). Real data; see ``data/camera/opencv_left_9x6/SOURCE.md``.

    Examples
    --------
    >>> d = load_opencv_left_9x6()
    >>> len(d.paths), d.pattern_size, d.image_size, round(float(d.reference["K"][0, 0]), 1)
    (13, (9, 6), (640, 480), 535.9)
    """
    import cv2

    folder = path("camera", "opencv_left_9x6")
    paths = sorted(folder.glob("left[0-9][0-9].jpg"))
    fs = cv2.FileStorage(str(folder / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    try:
        def num(key):
            return float(fs.getNode(key).real())

        ext = np.asarray(fs.getNode("extrinsic_parameters").mat(), dtype=float)
        ref = {
            "K": np.asarray(fs.getNode("camera_matrix").mat(), dtype=float),
            "dist": np.asarray(fs.getNode("distortion_coefficients").mat(), dtype=float).ravel(),
            "rms": num("avg_reprojection_error"),
            "per_view_rms": np.asarray(fs.getNode("per_view_reprojection_errors").mat(), dtype=float).ravel(),
            "rvecs": ext[:, :3],
            "tvecs": ext[:, 3:],
            "image_size": (int(num("image_width")), int(num("image_height"))),
            "flags": int(num("flags")),
        }
        pattern = (int(num("board_width")), int(num("board_height")))
        square = round(num("square_size"), 9)  # stored as float32 in the yml
        nframes = int(num("nframes"))
    finally:
        fs.release()
    if len(paths) != nframes:
        raise ValueError(f"{folder} holds {len(paths)} images but left_intrinsics.yml was made from {nframes}")
    return ChessboardImages(paths=paths, pattern_size=pattern, square_size=square,
                            image_size=ref["image_size"], reference=ref, source=folder)


__all__ += ["ChessboardImages", "load_opencv_left_9x6"]


# ---- magnetometer (section 3) --------------------------------------------------------------

@dataclass
class MagRecording:
    """A magnetometer recording: time stamps ``t`` (s, shape ``(N,)``) and readings ``mag`` ``(N, 3)``.

    ``unit`` names the unit of ``mag`` (``"counts"``, ``"Ga"``); ``acc`` and ``gyro``
    hold the accelerometer (m/s²) and gyroscope (rad/s) at the same time stamps
    when the log has them; ``rate`` is the mean sample rate (Hz); ``static``
    marks the still start when it is known.
    """

    t: np.ndarray
    mag: np.ndarray
    unit: str
    rate: float
    source: Path
    acc: np.ndarray | None = None
    gyro: np.ndarray | None = None
    static: np.ndarray | None = None


def load_qmc5883l_full_sphere() -> MagRecording:
    """A QMC5883L turned by hand over the whole sphere: raw counts, strong hard and soft iron (real).

    From tomisuarez2/MagnetometerCalibration (MIT): 22 745 samples at 50 Hz
    (455 s), the first 60 s still (``static``), then hand rotation. The logging
    sketch selects the ±2 G range; see ``data/mag/qmc5883l_full_sphere/SOURCE.md``.

    Examples
    --------
    >>> rec = load_qmc5883l_full_sphere()
    >>> rec.mag.shape, rec.unit, rec.rate, int(rec.static.sum())
    ((22745, 3), 'counts', 50.0, 3000)
    """
    folder = path("mag", "qmc5883l_full_sphere")
    f = folder / "filtered_raw_data.csv"
    with open(f) as fh:
        head = [fh.readline().strip() for _ in range(3)]
    try:
        rate = float(head[0].split(",")[1])
        t_init = float(head[1].split(",")[1])
    except (IndexError, ValueError):
        raise ValueError(f"{f} does not start with the 'Fs,<Hz>' and 'Initialization time,<s>' lines") from None
    if head[2].replace(" ", "") != "mx,my,mz":
        raise ValueError(f"{f}: expected the column header 'mx,my,mz', found {head[2]!r}")
    mag = np.loadtxt(f, delimiter=",", skiprows=3, ndmin=2).astype(float)
    t = np.arange(len(mag)) / rate
    return MagRecording(t=t, mag=mag, unit="counts", rate=rate, source=folder, static=t < t_init)


def load_px4_bench_magnetometer(unique: bool = True) -> MagRecording:
    """Magnetometer (gauss), accelerometer (m/s²) and gyroscope of the PX4 bench ULog, ``sensor_combined`` (real).

    The board rests on a bench and is rocked by hand for a few seconds (roll
    about ±22°, pitch ±9°); the field norm is 0.45–0.51 Ga. ``sensor_combined``
    runs at about 248 Hz but repeats each magnetometer sample until the next
    one arrives; ``unique=True`` keeps only the rows where the magnetometer
    changed (about 6 000, some 87 Hz). ``rate`` is the mean rate of what is kept.
    See ``data/imu/px4_bench_ulog/SOURCE.md``.

    Examples
    --------
    >>> rec = load_px4_bench_magnetometer()
    >>> rec.unit, rec.mag.shape[1], bool(0.44 < np.linalg.norm(rec.mag, axis=1).mean() < 0.52)
    ('Ga', 3, True)
    """
    from pyulog import ULog

    folder = path("imu", "px4_bench_ulog")
    sc = ULog(str(folder / "sample.ulg"), ["sensor_combined"]).get_dataset("sensor_combined").data
    t = sc["timestamp"] * 1e-6
    mag = np.column_stack([sc[f"magnetometer_ga[{i}]"] for i in range(3)]).astype(float)
    acc = np.column_stack([sc[f"accelerometer_m_s2[{i}]"] for i in range(3)]).astype(float)
    gyro = np.column_stack([sc[f"gyro_rad[{i}]"] for i in range(3)]).astype(float)
    if unique:
        keep = np.r_[True, np.any(np.diff(mag, axis=0) != 0, axis=1)]
        t, mag, acc, gyro = t[keep], mag[keep], acc[keep], gyro[keep]
    rate = (len(t) - 1) / (t[-1] - t[0])
    return MagRecording(t=t, mag=mag, unit="Ga", rate=float(rate), source=folder, acc=acc, gyro=gyro)


__all__ += ["MagRecording", "load_qmc5883l_full_sphere", "load_px4_bench_magnetometer"]


# ---- ultrasonic, barometer, laser (sections 4–6) --------------------------------------------

@dataclass
class HeightFlight:
    """The height sensors of a real PX4 flight (44 s, LIDAR-Lite pointing down, barometer, GPS).

    Times are seconds since the start of the log. Barometer (``vehicle_air_data``):
    ``baro_alt`` (m, ISA altitude for 1013.25 hPa), ``baro_pressure`` (Pa),
    ``baro_temp_c`` (°C). Range finder (``distance_sensor``): ``range`` (m, along the
    sensor axis), ``range_quality`` (%), ``range_limits`` (min, max) (m). GPS
    (``vehicle_gps_position``): ``gps_alt`` (m above mean sea level), ``gps_vel_d``
    (m/s, down), ``gps_speed`` (m/s, horizontal), ``gps_epv`` (m), ``gps_lat`` /
    ``gps_lon`` (deg). Attitude (``vehicle_attitude``): ``psi``, ``theta``, ``phi`` (rad, ZYX).
    ``t_landed``: when the land detector reported the vehicle landed. ``params``:
    the rangefinder and barometer parameters of the log.
    """

    t_baro: np.ndarray
    baro_alt: np.ndarray
    baro_pressure: np.ndarray
    baro_temp_c: np.ndarray
    t_range: np.ndarray
    range: np.ndarray
    range_quality: np.ndarray
    range_limits: tuple
    t_gps: np.ndarray
    gps_alt: np.ndarray
    gps_vel_d: np.ndarray
    gps_speed: np.ndarray
    gps_epv: np.ndarray
    gps_lat: np.ndarray
    gps_lon: np.ndarray
    t_att: np.ndarray
    psi: np.ndarray
    theta: np.ndarray
    phi: np.ndarray
    t_landed: float
    params: dict
    source: Path


def load_px4_flight_lidarlite() -> HeightFlight:
    """A real PX4 flight with a downward LIDAR-Lite, the barometer and GPS (Auterion, MIT).

    PX4 on a Pixhawk 2 (FMU v3), 2019-05-13 near Zürich, 44 s: the log starts in
    the air at about 6 m, climbs to 11 m, flies around and lands at 42.9 s.
    Range finder at 9 Hz (0.05–25 m), barometer 2.8 Hz on average (logged
    irregularly), GPS 4.5 Hz, attitude 28 Hz. Read with pyulog; see
    ``data/baro_range/px4_flight_lidarlite/SOURCE.md``.

    Examples
    --------
    >>> f = load_px4_flight_lidarlite()
    >>> len(f.t_range), len(f.t_baro), len(f.t_gps), round(f.t_landed, 1)
    (361, 110, 179, 42.9)
    """
    from . import _ulog
    from .rotation import Rotation, matrix_to_euler

    folder = path("baro_range", "px4_flight_lidarlite")
    topics = ["vehicle_air_data", "distance_sensor", "vehicle_gps_position", "vehicle_attitude",
              "vehicle_land_detected"]
    ulog = _ulog.open_ulog(folder / "esc_status_log.ulg", topics)
    tb, air = _ulog.topic(ulog, "vehicle_air_data", ["baro_alt_meter", "baro_pressure_pa", "baro_temp_celcius"])
    tr, rng = _ulog.topic(ulog, "distance_sensor", ["current_distance", "signal_quality", "min_distance",
                                                   "max_distance", "orientation"])
    if not (rng["orientation"] == 25).all():
        raise ValueError("the distance_sensor does not point down (orientation 25) throughout the log")
    tg, gps = _ulog.topic(ulog, "vehicle_gps_position", ["alt", "lat", "lon", "vel_d_m_s", "vel_m_s", "epv"])
    ta, att = _ulog.topic(ulog, "vehicle_attitude", ["q[0]", "q[1]", "q[2]", "q[3]"])
    tl, land = _ulog.topic(ulog, "vehicle_land_detected", ["landed"])
    q = np.c_[att["q[1]"], att["q[2]"], att["q[3]"], att["q[0]"]]  # PX4 stores w first
    psi, theta, phi = matrix_to_euler(Rotation.from_quat(q).as_matrix()).T
    landed = np.flatnonzero(land["landed"].astype(bool))
    names = ["SENS_EN_LL40LS", "EKF2_HGT_MODE", "EKF2_RNG_POS_Z", "EKF2_RNG_NOISE", "EKF2_BARO_NOISE"]
    return HeightFlight(
        t_baro=tb, baro_alt=air["baro_alt_meter"].astype(float),
        baro_pressure=air["baro_pressure_pa"].astype(float), baro_temp_c=air["baro_temp_celcius"].astype(float),
        t_range=tr, range=rng["current_distance"].astype(float),
        range_quality=rng["signal_quality"].astype(float),
        range_limits=(float(rng["min_distance"][0]), float(rng["max_distance"][0])),
        t_gps=tg, gps_alt=gps["alt"] * 1e-3, gps_vel_d=gps["vel_d_m_s"].astype(float),
        gps_speed=gps["vel_m_s"].astype(float), gps_epv=gps["epv"].astype(float),
        gps_lat=gps["lat"] * 1e-7, gps_lon=gps["lon"] * 1e-7,
        t_att=ta, psi=psi, theta=theta, phi=phi,
        t_landed=float(tl[landed[0]]) if len(landed) else float("nan"),
        params={n: _ulog.parameter(ulog, n) for n in names}, source=folder)


def _read_static_csv(p, columns):
    with open(p) as f:
        head = [next(f).strip().split(",") for _ in range(3)]
    if head[0][0] != "Fs" or head[1][0] != "Logging time" or head[2] != columns:
        raise ValueError(f"{p} does not start with the expected 'Fs / Logging time / {','.join(columns)}' header")
    data = np.loadtxt(p, delimiter=",", skiprows=3, ndmin=2)
    return float(head[0][1]), float(head[1][1]), data


@dataclass
class StaticBaro:
    """A still barometer: altitude ``h`` (m, relative), ``temp_c`` (°C), time ``t`` (s), interval ``dt`` (s)."""

    t: np.ndarray
    h: np.ndarray
    temp_c: np.ndarray
    dt: float
    source: Path


def load_ms5611_static() -> StaticBaro:
    """A still MS5611 (GY-63 board), 80 Hz for 400 s: relative altitude and temperature (MIT).

    31 991 samples; the altitude comes in steps of about 9 cm (the sensor's
    pressure resolution). See ``data/baro_range/ms5611_static/SOURCE.md``.

    Examples
    --------
    >>> b = load_ms5611_static()
    >>> len(b.h), round(b.dt, 4)
    (31991, 0.0125)
    """
    folder = path("baro_range", "ms5611_static")
    fs, t_log, data = _read_static_csv(folder / "static_bar_alt_data.csv", ["h", "temp"])
    dt = t_log / len(data)
    if abs(dt * fs - 1) > 0.01:
        raise ValueError(f"{folder}: {len(data)} samples in {t_log} s do not match the stated {fs} Hz")
    return StaticBaro(t=np.arange(len(data)) * dt, h=data[:, 0], temp_c=data[:, 1], dt=dt, source=folder)


@dataclass
class StaticRange:
    """A still range finder: range ``d`` (m), time ``t`` (s), interval ``dt`` (s), and the nominal rate."""

    t: np.ndarray
    d: np.ndarray
    dt: float
    nominal_rate_hz: float
    source: Path


def load_vl53l0x_static() -> StaticRange:
    """A still VL53L0X time-of-flight sensor aimed at a target about 75 mm away, for 1 h (MIT).

    200 244 integer millimetre readings, returned in metres. The header says
    50 Hz (the sensor's 20 ms timing budget), but the logger ran for 3600 s of
    wall-clock time and received 200 244 lines, so the real interval is
    3600 s / 200 244 ≈ 18.0 ms (55.6 Hz); ``dt`` is that. See
    ``data/baro_range/vl53l0x_static/SOURCE.md``.

    Examples
    --------
    >>> r = load_vl53l0x_static()
    >>> len(r.d), round(r.dt * 1e3, 2), r.nominal_rate_hz
    (200244, 17.98, 50.0)
    """
    folder = path("baro_range", "vl53l0x_static")
    fs, t_log, data = _read_static_csv(folder / "static_tof_dist_data_1_h.csv", ["d"])
    dt = t_log / len(data)
    return StaticRange(t=np.arange(len(data)) * dt, d=data[:, 0] * 1e-3, dt=dt, nominal_rate_hz=fs,
                       source=folder)


@dataclass
class LaserScan:
    """One 2-D scan: ``angles`` (rad, counter-clockwise from the scanner's x axis) and ``ranges`` (m)."""

    angles: np.ndarray
    ranges: np.ndarray
    source: Path


def load_scan_360() -> LaserScan:
    """One real 360° 2-D laser scan of a small room-like scene, 154 returns (PythonRobotics, MIT).

    Ranges 0.26–1.13 m; upstream does not say which sensor recorded it. See
    ``data/laser/scan_360/SOURCE.md``.

    Examples
    --------
    >>> s = load_scan_360()
    >>> len(s.ranges), round(float(s.ranges.min()), 3), round(float(s.ranges.max()), 3)
    (154, 0.261, 1.126)
    """
    folder = path("laser", "scan_360")
    data = np.loadtxt(folder / "lidar01.csv", delimiter=",", ndmin=2)
    if data.shape[1] != 2:
        raise ValueError(f"{folder / 'lidar01.csv'} should have two columns angle_rad,range_m")
    return LaserScan(angles=data[:, 0], ranges=data[:, 1], source=folder)


__all__ += ["HeightFlight", "load_px4_flight_lidarlite", "StaticBaro", "load_ms5611_static",
            "StaticRange", "load_vl53l0x_static", "LaserScan", "load_scan_360"]


# ---- ArduPilot DataFlash log (sections 1–3, 9) ------------------------------------------------

@dataclass
class BaroRecording:
    """A barometer: ``t`` (s), ``alt`` (m, relative to the first reading), ``pressure`` (Pa), ``temp_c`` (°C)."""

    t: np.ndarray
    alt: np.ndarray
    pressure: np.ndarray
    temp_c: np.ndarray


@dataclass
class ArdupilotLog:
    """An ArduPilot DataFlash log in the course's arrays and units.

    ``imu``: one :class:`ImuRecording` per IMU (``t`` s, ``acc`` m/s² and ``gyro`` rad/s as
    ArduPilot calibrated them, body frame FRD, ``temp_c`` °C); ``mag``: one
    :class:`MagRecording` per compass (``unit`` ``"mGa"``, milligauss, *after* ArduPilot's
    offsets and soft-iron matrix); ``baro``: :class:`BaroRecording`; ``gps``: the ``GPS``
    columns (``Lat``/``Lng`` deg, ``Alt`` m, ``Spd`` m/s, ``NSats``, ``Status``, ``t`` s);
    ``params``: all parameters; ``t_rest``: a window (s) in which the vehicle rests;
    ``t_armed``: when the motors start (``CTUN.ThrOut`` above zero); ``t_takeoff``: when the
    barometer first reads 1 m above its level at rest; ``t_touchdown``: the first reading of
    more than 3 g after take-off (the landing, a hard one in this log); ``dataflash``:
    everything the log holds (:class:`mcsensors.mavlink.DataflashLog`).
    """

    imu: tuple
    mag: tuple
    baro: BaroRecording
    gps: dict
    params: dict
    t_rest: tuple
    t_armed: float
    t_takeoff: float
    t_touchdown: float
    version: str
    dataflash: object
    source: Path


def _copy_arrays(d):
    return {k: v.copy() for k, v in d.items()}


def _read_dataflash_cached(p):
    from . import mavlink

    key = (str(p), p.stat().st_mtime_ns)
    if _DATAFLASH_CACHE.get("key") != key:
        types = ["IMU", "IMU2", "IMU3", "MAG", "MAG2", "MAG3", "BARO", "GPS", "CTUN", "ATT", "MODE"]
        _DATAFLASH_CACHE.update(key=key, log=mavlink.read_dataflash(p, types=types))
    return _DATAFLASH_CACHE["log"]


_DATAFLASH_CACHE: dict = {}


def load_ardupilot_pixhawk_dataflash() -> ArdupilotLog:
    """ArduCopter 3.3 on a Pixhawk: three IMUs with temperatures, BARO, GPS, MAG and 491 parameters (real).

    ``log171.bin`` of dronekit-la-testdata (CC BY-SA 3.0), read with pymavlink
    (:func:`mcsensors.mavlink.read_dataflash`; the first call takes about 3 s, later calls reuse
    it). Board time 11.5–254 s: at rest on the ground (``t_rest``, 30–70 s) while IMU3 warms,
    armed at 74.7 s, airborne from 85 s, a hard touch-down at 239 s (readings above 3 g for
    about 2 s), then on the ground. Each IMU at 50 Hz; IMU 25.6 → 30.4 °C, IMU2
    27.6 → 32.3 °C, IMU3 25.6 → 41.8 °C. See ``data/imu/ardupilot_pixhawk_dataflash/SOURCE.md``.

    Examples
    --------
    >>> log = load_ardupilot_pixhawk_dataflash()
    >>> len(log.imu), log.imu[2].acc.shape, log.version
    (3, (11916, 3), 'APM:Copter V3.3-dev (ae3192b8)')
    >>> round(float(log.imu[2].temp_c[-1]), 1), round(log.t_armed, 1), round(log.t_takeoff, 1), log.mag[0].unit
    (41.8, 74.7, 85.0, 'mGa')
    """
    folder = path("imu", "ardupilot_pixhawk_dataflash")
    df = _read_dataflash_cached(folder / "log171.bin")
    imus = []
    for name in ("IMU", "IMU2", "IMU3"):
        m = df[name]
        imus.append(ImuRecording(t=m["t"].copy(), acc=df.vector(name, "Acc"), gyro=df.vector(name, "Gyr"),
                                 source=folder, temp_c=m["Temp"].copy()))
    mags = []
    for name in ("MAG", "MAG2", "MAG3"):
        if name in df.messages:
            t = df[name]["t"].copy()
            mags.append(MagRecording(t=t, mag=df.vector(name, "Mag"), unit="mGa",
                                     rate=float((len(t) - 1) / (t[-1] - t[0])), source=folder))
    b = df["BARO"]
    baro = BaroRecording(t=b["t"].copy(), alt=b["Alt"].copy(), pressure=b["Press"].copy(), temp_c=b["Temp"].copy())
    ctun = df["CTUN"]
    t_rest = (30.0, 70.0)

    def first(t, mask):
        i = np.flatnonzero(mask)
        return float(t[i[0]]) if len(i) else float("nan")

    t_armed = first(ctun["t"], ctun["ThrOut"] > 0)
    level = baro.alt[(baro.t > t_rest[0]) & (baro.t < t_rest[1])].mean()
    t_takeoff = first(baro.t, (baro.t > t_armed) & (baro.alt > level + 1.0))
    a0 = imus[0]
    t_touchdown = first(a0.t, (a0.t > t_takeoff) & (np.linalg.norm(a0.acc, axis=1) > 3 * 9.80665))
    version = next((s for s in df.text if s.startswith(("APM:", "ArduCopter", "ArduPlane", "ArduRover"))), "")
    return ArdupilotLog(imu=tuple(imus), mag=tuple(mags), baro=baro, gps=_copy_arrays(df["GPS"]),
                        params=dict(df.params), t_rest=t_rest, t_armed=t_armed, t_takeoff=t_takeoff,
                        t_touchdown=t_touchdown, version=version, dataflash=df, source=folder)


__all__ += ["BaroRecording", "ArdupilotLog", "load_ardupilot_pixhawk_dataflash"]


# ---- HC-SR04 bench test (section 4) -----------------------------------------------------------

@dataclass
class RangeBench:
    """A range finder against a tape measure: ``reading`` and ``truth`` (m, same length).

    ``repeatability``: readings (m) of five separate set-ups at about the same distance;
    ``drift``: ``{period: readings (m)}``, the sensor left in place; ``drift_minutes``:
    when each period started; ``assumed_speed``: the speed of sound the logger's conversion
    implies (m/s): ``pulseIn / 58.00`` µs per cm is ``2 cm / 58 µs`` = 344.8 m/s, although the
    sketch's comment says 340 m/s.
    """

    reading: np.ndarray
    truth: np.ndarray
    repeatability: np.ndarray
    drift: dict
    drift_minutes: dict
    assumed_speed: float
    source: Path


def load_hcsr04_bench() -> RangeBench:
    """An HC-SR04 on a bench, read by an Arduino (``pulseIn / 58``): 29 distances, repeatability, drift (real).

    From ElijahWeddle/MRE_320 (MIT). Truth from a tape measure, 0.3175 cm to 396.24 cm (inch
    marks); readings in cm converted to m here. Below about 5 cm the sensor is blind; near
    0.7–1.5 m a few rows read low (off-axis echoes). Five set-ups at about 60 cm, and three
    periods at 0, 2.5 and 5 min. Air temperature not logged. See
    ``data/ultrasonic/hcsr04_bench/SOURCE.md``.

    Examples
    --------
    >>> b = load_hcsr04_bench()
    >>> len(b.truth), round(float(b.truth[-1]), 4), len(b.repeatability), [len(v) for v in b.drift.values()]
    (29, 3.9624, 5, [10, 8, 6])
    """
    folder = path("ultrasonic", "hcsr04_bench")
    f = folder / "HCSR04_data.md"
    lines = [ln.strip() for ln in f.read_text().splitlines()]
    section, rows, rep, drift, period = None, [], [], {}, None
    for ln in lines:
        low = ln.lower()
        if "accuracy data" in low:
            section = "acc"
        elif "repeatability" in low:
            section = "rep"
        elif "drift data" in low:
            section = "drift"
        elif low.startswith("period") and section == "drift" and low.split()[-1].isdigit():
            period = int(low.split()[-1])
            drift[period] = []
        else:
            parts = ln.replace("\t", " ").split()
            try:
                vals = [float(v) for v in parts]
            except ValueError:
                continue
            if not vals:
                continue
            if section == "acc" and len(vals) == 2:
                rows.append(vals)
            elif section == "rep" and len(vals) == 1:
                rep.append(vals[0])
            elif section == "drift" and period is not None and len(vals) == 1:
                drift[period].append(vals[0])
    if len(rows) != 29 or len(rep) != 5 or sorted(drift) != [1, 2, 3]:
        raise ValueError(f"{f}: expected 29 accuracy rows, 5 repeatability readings and drift periods 1–3, "
                         f"found {len(rows)}, {len(rep)} and {sorted(drift)}")
    a = np.array(rows) * 1e-2
    return RangeBench(reading=a[:, 0], truth=a[:, 1], repeatability=np.array(rep) * 1e-2,
                      drift={k: np.array(v) * 1e-2 for k, v in drift.items()},
                      drift_minutes={1: 0.0, 2: 2.5, 3: 5.0}, assumed_speed=2e-2 / 58e-6, source=folder)


__all__ += ["RangeBench", "load_hcsr04_bench"]

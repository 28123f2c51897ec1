r"""ArduPilot DataFlash logs, MAVLink telemetry logs and live MAVLink recording (sections 1–5, 7).

The lecture's own IMU experiment read a Pixhawk over MAVLink. This module does the same with
`pymavlink <https://pypi.org/project/pymavlink/>`_ (the reference implementation of the protocol;
no parser is written here) and returns numpy arrays in SI units, the conventions of the course:
rows ``(N, 3)``, seconds, m/s², rad/s, Pa, metres, body frame FRD.

* :func:`read_dataflash` reads an ArduPilot DataFlash ``.bin`` log (what the flight controller
  writes to its SD card) into ``{message type: {column: array}}`` plus its parameters;
* :func:`read_tlog` reads a MAVLink telemetry log ``.tlog`` (what QGroundControl and Mission
  Planner save) into a :class:`MavlinkRecording`, the same object :func:`record` returns;
* :func:`record` records ``RAW_IMU``, ``SCALED_IMU``, ``HIGHRES_IMU``, ``SCALED_PRESSURE``,
  ``GPS_RAW_INT`` and ``DISTANCE_SENSOR`` (or any other messages) live from a serial port or UDP,
  with a progress bar and a clean stop (Ctrl-C, a duration or a message count);
* :func:`simulate_vehicle` plays a resting vehicle that sends those messages over UDP on
  127.0.0.1, so the recorder can be tried (and is tested) without hardware.

Units of what :class:`MavlinkRecording` holds (converted from MAVLink's integers):

====================  =====================================================================
message               arrays
====================  =====================================================================
``SCALED_IMU[2,3]``   ``acc`` m/s² (from mG, 1 mG = 9.80665e-3 m/s²), ``gyro`` rad/s (from mrad/s),
                      ``mag`` gauss (from mgauss), ``temp_c`` °C (from c°C)
``HIGHRES_IMU``       ``acc`` m/s², ``gyro`` rad/s, ``mag`` gauss, ``pressure`` Pa (from hPa),
                      ``pressure_alt`` m, ``temp_c`` °C
``RAW_IMU``           ``acc``, ``gyro``, ``mag`` as sent (integers: raw ADC counts on PX4,
                      mG / mrad/s / mgauss on ArduPilot), ``temp_c`` °C
``SCALED_PRESSURE``   ``pressure`` Pa, ``pressure_diff`` Pa, ``temp_c`` °C
``GPS_RAW_INT``       ``lat``, ``lon`` degrees, ``alt`` m (MSL), ``speed`` m/s, ``course`` rad,
                      ``eph``, ``epv`` (dimensionless DOP), ``fix_type``, ``n_sats``
``DISTANCE_SENSOR``   ``range`` m, ``min_range``, ``max_range`` m, ``orientation``
====================  =====================================================================

Every message also has ``t`` (s, since the first recorded message, from the receiving
computer's clock or the tlog's time stamps) and ``t_boot`` (s, the autopilot's own time stamp).

Recording your own Pixhawk, step by step
----------------------------------------
1. **Close QGroundControl and Mission Planner** (and MAVProxy). A serial port can be opened by one
   program only; with a ground station open you get "device busy" or, on Windows,
   "access denied". (Alternatively let the ground station forward MAVLink to UDP: QGroundControl
   *Application Settings → MAVLink → forward*, Mission Planner *Ctrl-F → MAVLink* — then record
   from ``"udpin:127.0.0.1:14550"`` while it stays open.)
2. **Find the port.** USB: ``/dev/ttyACM0`` on Linux, ``/dev/tty.usbmodem*`` on macOS, ``COM3``
   (see Device Manager) on Windows. A telemetry radio on a USB–serial adapter: ``/dev/ttyUSB0``.
   ``python -m serial.tools.list_ports`` lists them.
3. **Baud rate.** Over USB the rate is ignored (any value works; 115200 is used). Over a radio or
   a UART it must match the flight controller's ``SERIALn_BAUD`` (ArduPilot, e.g. ``57`` = 57600 for
   TELEM1) or ``SER_TEL1_BAUD`` (PX4, usually 57600). A wrong rate gives no heartbeat.
4. **Stream rates.** :func:`record` asks the autopilot for each message at ``rate_hz`` with
   ``MAV_CMD_SET_MESSAGE_INTERVAL`` (and, for older ArduPilot, ``REQUEST_DATA_STREAM``). ArduPilot
   can also be set permanently with ``SRn_RAW_SENS`` (raw sensors, Hz) for the port you use; PX4
   with ``mavlink stream -d /dev/ttyACM0 -s HIGHRES_IMU -r 100`` in the MAVLink shell. A 57600 baud
   radio carries about 5 kB/s: one IMU message at 50 Hz already takes half of it. Use USB for
   calibration data.
5. **Record**, the board still or in the poses of the six-position method::

       from mcsensors import mavlink
       rec = mavlink.record("/dev/ttyACM0", duration=60, messages=["SCALED_IMU", "HIGHRES_IMU"],
                            tlog="my_board.tlog")
       imu = rec.imu("HIGHRES_IMU")          # ImuRecording: t (s), acc (m/s²), gyro (rad/s)

   Ctrl-C (or the notebook's stop button) ends it cleanly and keeps what was recorded; the
   ``.tlog`` keeps the raw messages, to be read again with :func:`read_tlog`.
6. Calibrate with :func:`mcsensors.accelerometer.calibrate` and store the result with
   :func:`mcsensors.accelerometer.to_ardupilot` or ``to_px4``.

Examples
--------
>>> import threading
>>> import numpy as np
>>> vehicle = threading.Thread(target=simulate_vehicle, args=(14561,),
...                            kwargs=dict(duration=3.0, rng=np.random.default_rng(0)))
>>> vehicle.start()
>>> rec = record("udpin:127.0.0.1:14561", count=40, messages=["SCALED_IMU"], progress=False)
>>> vehicle.join()
>>> acc = rec.imu("SCALED_IMU").acc
>>> acc.shape, bool(abs(acc[:, 2].mean() + 9.80665) < 0.05)
((40, 3), True)
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import validation
from ._compat import keyword_only, module_getattr
from .constants import G0

__all__ = [
    "STANDARD_MESSAGES", "DataflashLog", "MavlinkRecording", "read_dataflash", "read_tlog",
    "record", "simulate_vehicle",
]

# MAVLink's milli-g (mG) refer to standard gravity, mcsensors.constants.G0; G_MAVLINK was its old name here.
__getattr__ = module_getattr(__name__, {"G_MAVLINK": ("mcsensors.constants.G0", lambda: G0)})

#: What :func:`record` asks for by default.
STANDARD_MESSAGES = ("RAW_IMU", "SCALED_IMU", "HIGHRES_IMU", "SCALED_PRESSURE", "GPS_RAW_INT",
                     "DISTANCE_SENSOR")

_IMU3 = ("x{}", "y{}", "z{}")
# message -> list of (output name, source fields, scale)
_CONVERT = {
    "SCALED_IMU": [("acc", "acc", G0 * 1e-3), ("gyro", "gyro", 1e-3), ("mag", "mag", 1e-3),
                   ("temp_c", "temperature", 1e-2), ("t_boot", "time_boot_ms", 1e-3)],
    "HIGHRES_IMU": [("acc", "acc", 1.0), ("gyro", "gyro", 1.0), ("mag", "mag", 1.0),
                    ("pressure", "abs_pressure", 100.0), ("pressure_diff", "diff_pressure", 100.0),
                    ("pressure_alt", "pressure_alt", 1.0), ("temp_c", "temperature", 1.0),
                    ("t_boot", "time_usec", 1e-6)],
    "RAW_IMU": [("acc", "acc", 1.0), ("gyro", "gyro", 1.0), ("mag", "mag", 1.0),
                ("temp_c", "temperature", 1e-2), ("t_boot", "time_usec", 1e-6)],
    "SCALED_PRESSURE": [("pressure", "press_abs", 100.0), ("pressure_diff", "press_diff", 100.0),
                        ("temp_c", "temperature", 1e-2), ("t_boot", "time_boot_ms", 1e-3)],
    "GPS_RAW_INT": [("lat", "lat", 1e-7), ("lon", "lon", 1e-7), ("alt", "alt", 1e-3),
                    ("speed", "vel", 1e-2), ("course", "cog", np.pi / 18000.0),
                    ("eph", "eph", 1e-2), ("epv", "epv", 1e-2), ("fix_type", "fix_type", 1),
                    ("n_sats", "satellites_visible", 1), ("t_boot", "time_usec", 1e-6)],
    "DISTANCE_SENSOR": [("range", "current_distance", 1e-2), ("min_range", "min_distance", 1e-2),
                        ("max_range", "max_distance", 1e-2), ("orientation", "orientation", 1),
                        ("t_boot", "time_boot_ms", 1e-3)],
}
_CONVERT["SCALED_IMU2"] = _CONVERT["SCALED_IMU3"] = _CONVERT["SCALED_IMU"]
_CONVERT["SCALED_PRESSURE2"] = _CONVERT["SCALED_PRESSURE3"] = _CONVERT["SCALED_PRESSURE"]


def _convert(mtype: str, rows: list[dict], t: np.ndarray) -> dict:
    """Rows of one message type (``msg.to_dict()``) as SI arrays (see the module docstring)."""
    out = {"t": np.asarray(t, float)}
    spec = _CONVERT.get(mtype)
    if spec is None:                       # any other message: its numeric fields as they are
        for k in rows[0]:
            v = [r[k] for r in rows]
            if all(isinstance(x, (int, float)) for x in v):
                out[k] = np.asarray(v, float)
        return out
    for name, src, scale in spec:
        if src in ("acc", "gyro", "mag"):
            cols = [c.format(src) for c in _IMU3]
            out[name] = np.array([[r.get(c, np.nan) for c in cols] for r in rows], float) * scale
        else:
            out[name] = np.array([r.get(src, np.nan) for r in rows], float) * scale
    if mtype == "RAW_IMU" and "temp_c" in out:
        out["temp_c"] = np.where(out["temp_c"] == 0, np.nan, out["temp_c"])  # 0: not sent
    return out


@dataclass
class MavlinkRecording:
    """MAVLink messages as arrays: ``messages[type][name]`` (see the module docstring for units).

    ``source`` names the device or file; ``counts`` the number of messages of each type;
    ``stopped_by`` says why recording ended (``"count"``, ``"duration"``, ``"interrupt"``,
    ``"timeout"`` or ``"end of file"``); ``sysid`` is the vehicle's MAVLink system id.
    """

    messages: dict
    source: str
    stopped_by: str = ""
    sysid: int | None = None
    counts: dict = field(default_factory=dict)

    def __getitem__(self, mtype: str) -> dict:
        if mtype not in self.messages:
            raise KeyError(f"no {mtype} message was recorded; the recording has "
                           f"{sorted(self.messages) or 'none'} (ask for it with messages=[...] and check "
                           "the stream rate, see mcsensors.mavlink)")
        return self.messages[mtype]

    def imu(self, mtype: str = "SCALED_IMU"):
        """One IMU message as a :class:`mcsensors.datasets.ImuRecording` (``t``, ``acc``, ``gyro``, ``temp_c``, ``mag``).

        Raises
        ------
        ValueError
            If ``mtype`` is not an IMU message.
        """
        from .datasets import ImuRecording

        if mtype not in ("RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "HIGHRES_IMU"):
            raise ValueError(f"{mtype} is not an IMU message: use RAW_IMU, SCALED_IMU[2,3] or HIGHRES_IMU")
        m = self[mtype]
        return ImuRecording(t=m["t"], acc=m["acc"], gyro=m["gyro"], source=Path(self.source),
                            temp_c=m["temp_c"], mag=m["mag"])


def _mavutil():
    """pymavlink's ``mavutil`` with the MAVLink 2 ``ardupilotmega`` dialect (a superset of ``common``).

    pymavlink picks MAVLink 1 unless ``MAVLINK20`` is set; MAVLink 1 cannot parse the MAVLink 2
    frames that PX4 and ArduPilot send today, nor the extension fields (``temperature`` …).
    """
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
        os.environ["MAVLINK20"] = "1"
        mavutil.set_dialect("ardupilotmega")
    return mavutil


# ---- DataFlash ----------------------------------------------------------------------------------

@dataclass
class DataflashLog:
    """An ArduPilot DataFlash log: ``messages[type][column]`` arrays, ``params``, ``text`` (MSG lines).

    ``messages[type]["t"]`` is the time stamp in seconds (from ``TimeUS`` or ``TimeMS``, the
    board's time since boot). Columns keep ArduPilot's names and units (``IMU``: ``AccX…`` m/s²,
    ``GyrX…`` rad/s, ``Temp`` °C; ``BARO``: ``Alt`` m, ``Press`` Pa; ``MAG``: ``MagX…`` mGauss).
    """

    messages: dict
    params: dict
    text: list
    source: Path

    def __getitem__(self, mtype: str) -> dict:
        if mtype not in self.messages:
            raise KeyError(f"the log has no {mtype} messages; it has {sorted(self.messages)}")
        return self.messages[mtype]

    def vector(self, mtype: str, prefix: str) -> np.ndarray:
        """Columns ``prefix + X, Y, Z`` of one message as an ``(N, 3)`` array, e.g. ``vector("IMU", "Acc")``."""
        m = self[mtype]
        cols = [prefix + ax for ax in "XYZ"]
        missing = [c for c in cols if c not in m]
        if missing:
            raise KeyError(f"{mtype} has no columns {missing}; it has {sorted(m)}")
        return np.column_stack([m[c] for c in cols])


@keyword_only(1)
def read_dataflash(path, *, types=None) -> DataflashLog:
    """Read an ArduPilot DataFlash ``.bin`` log with :class:`pymavlink.DFReader.DFReader_binary`.

    Parameters
    ----------
    path : str or Path
    types : iterable of str, optional
        Message types to keep (``"IMU"``, ``"IMU2"``, ``"BARO"``, …); all numeric ones if omitted.
        The parameters (``PARM``) and text messages (``MSG``) are always kept.

    Returns
    -------
    DataflashLog

    Examples
    --------
    >>> from mcsensors import datasets
    >>> log = read_dataflash(datasets.path("imu", "ardupilot_pixhawk_dataflash", "log171.bin"), types=["IMU3"])
    >>> log.vector("IMU3", "Acc").shape, log.text[0]
    ((11916, 3), 'APM:Copter V3.3-dev (ae3192b8)')
    >>> round(log.params["INS_ACC3OFFS_X"], 4)
    0.17
    """
    from pymavlink import DFReader

    p = validation.file(path, "an ArduPilot DataFlash .bin log")
    if p.suffix.lower() == ".tlog":
        raise ValueError(f"{p} is a MAVLink telemetry log: read it with read_tlog")
    log = DFReader.DFReader_binary(str(p), zero_time_base=False)
    keep = None if types is None else set(types)
    rows: dict[str, list] = {}
    text = []
    wanted = None if keep is None else sorted(keep | {"MSG"})
    while True:
        # with types, DFReader jumps from one wanted message to the next (it still reads PARM)
        m = log.recv_msg() if wanted is None else log.recv_match(type=wanted)
        if m is None:
            break
        t = m.get_type()
        if t == "MSG":
            text.append(m.Message)
            continue
        if keep is not None and t not in keep:
            continue
        if t in ("FMT", "PARM", "FMTU", "UNIT", "MULT"):
            continue
        rows.setdefault(t, []).append(m.to_dict())
    if keep is not None and not (keep <= set(rows)):
        raise ValueError(f"{p} has no {sorted(keep - set(rows))} messages")
    messages = {}
    for t, rs in rows.items():
        d = {}
        for k in rs[0]:
            if k == "mavpackettype":
                continue
            v = [r.get(k) for r in rs]
            if all(isinstance(x, (int, float)) for x in v):
                d[k] = np.asarray(v, float)
        if "TimeUS" in d:
            d["t"] = d["TimeUS"] * 1e-6
        elif "TimeMS" in d:
            d["t"] = d["TimeMS"] * 1e-3
        messages[t] = d
    if not log.params:
        raise ValueError(f"{p} holds no parameters (PARM messages): is it a complete DataFlash log?")
    return DataflashLog(messages=messages, params=dict(log.params), text=text, source=p)


# ---- tlog and live ------------------------------------------------------------------------------

def _collect(conn, types, *, count, duration, progress, stop_time, source, idle_timeout=None, tlog_file=None):
    """Read messages from a pymavlink connection until count / duration / Ctrl-C / end of file."""
    rows: dict[str, list] = {}
    times: dict[str, list] = {}
    n = 0
    bar = None
    if progress:
        from tqdm.auto import tqdm
        if count:
            bar = tqdm(total=count, unit="msg", desc=f"recording {source}")
        elif duration:
            bar = tqdm(total=duration, unit="s", desc=f"recording {source}",
                       bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s")
        else:
            bar = tqdm(unit="msg", desc=f"recording {source} (Ctrl-C or ■ to stop)")
    t_start = time.monotonic()
    t0 = None
    stopped_by = "end of file"
    last = t_start
    shown = 0.0
    try:
        while True:
            m = conn.recv_match(type=list(types) if types else None, blocking=stop_time, timeout=0.2)
            now = time.monotonic()
            if m is None:
                if not stop_time:            # a file: nothing more
                    stopped_by = "end of file"
                    break
                if duration is not None and now - t_start >= duration:
                    stopped_by = "duration"
                    break
                if idle_timeout is not None and now - last > idle_timeout:
                    stopped_by = "timeout"
                    break
                continue
            mtype = m.get_type()
            if mtype == "BAD_DATA":
                continue
            last = now
            ts = getattr(m, "_timestamp", None) if not stop_time else time.time()
            if tlog_file is not None:         # the tlog format: big-endian µs since 1970, then the frame
                tlog_file.write(struct.pack(">Q", int(ts * 1e6)) + m.get_msgbuf())
            t0 = ts if t0 is None else t0
            rows.setdefault(mtype, []).append(m.to_dict())
            times.setdefault(mtype, []).append(ts - t0)
            n += 1
            if bar is not None:
                if count:
                    bar.update(1)
                elif duration and now - t_start - shown >= 0.1:
                    bar.update(min(duration, now - t_start) - shown)
                    shown = min(duration, now - t_start)
                elif not duration:
                    bar.update(1)
            if count is not None and n >= count:
                stopped_by = "count"
                break
            if duration is not None and stop_time and now - t_start >= duration:
                stopped_by = "duration"
                break
    except KeyboardInterrupt:
        stopped_by = "interrupt"
    finally:
        if bar is not None:
            bar.close()
    messages = {t: _convert(t, rs, times[t]) for t, rs in rows.items()}
    return messages, stopped_by, {t: len(rs) for t, rs in rows.items()}


@keyword_only(1)
def read_tlog(path, *, messages=STANDARD_MESSAGES) -> MavlinkRecording:
    """Read a MAVLink telemetry log ``.tlog`` (QGroundControl, Mission Planner, :func:`record`).

    Parameters
    ----------
    path : str or Path
    messages : iterable of str or None
        Message types to keep (``None``: all).

    Returns
    -------
    MavlinkRecording
        ``t`` from the tlog's time stamps (s since the first kept message).
    """
    mavutil = _mavutil()

    p = validation.file(path, "a MAVLink .tlog")
    if p.suffix.lower() == ".bin":
        raise ValueError(f"{p} is a DataFlash log: read it with read_dataflash")
    conn = mavutil.mavlink_connection(str(p), notimestamps=False)
    try:
        msgs, stopped_by, counts = _collect(conn, messages, count=None, duration=None, progress=False,
                                            stop_time=False, source=p.name)
    finally:
        conn.close()
    if not msgs:
        raise ValueError(f"{p} holds none of the messages {list(messages)}")
    return MavlinkRecording(messages=msgs, source=str(p), stopped_by=stopped_by, counts=counts)


def _request_streams(conn, types, rate_hz):
    mavutil = _mavutil()

    mav = mavutil.mavlink
    interval_us = 1e6 / rate_hz
    for t in types:
        msg_id = getattr(mav, f"MAVLINK_MSG_ID_{t}", None)
        if msg_id is not None:
            conn.mav.command_long_send(conn.target_system, conn.target_component,
                                       mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us,
                                       0, 0, 0, 0, 0)
    # Older ArduPilot ignores SET_MESSAGE_INTERVAL: ask for the stream groups as well.
    for stream in (mav.MAV_DATA_STREAM_RAW_SENSORS, mav.MAV_DATA_STREAM_EXTENDED_STATUS,
                   mav.MAV_DATA_STREAM_EXTRA3):
        conn.mav.request_data_stream_send(conn.target_system, conn.target_component, stream,
                                          int(round(rate_hz)), 1)


def record(device: str, *, messages=STANDARD_MESSAGES, duration: float | None = None,
           count: int | None = None, baud: int = 115200, rate_hz: float | None = 50.0,
           heartbeat_timeout: float = 10.0, idle_timeout: float = 5.0, tlog=None,
           progress: bool = True) -> MavlinkRecording:
    """Record MAVLink messages from a flight controller into arrays (see the step-by-step guide above).

    Parameters
    ----------
    device : str
        A serial port (``"/dev/ttyACM0"``, ``"COM3"``) or a pymavlink address
        (``"udpin:127.0.0.1:14550"``, ``"tcp:127.0.0.1:5760"``).
    messages : iterable of str
        Message types to record (default :data:`STANDARD_MESSAGES`).
    duration : float, optional
        Stop after this many seconds.
    count : int, optional
        Stop after this many messages (of the chosen types, all together). With neither
        ``duration`` nor ``count`` it records until Ctrl-C (or the kernel's stop button).
    baud : int
        Serial baud rate (ignored over USB and UDP; must match ``SERIALn_BAUD`` over a radio).
    rate_hz : float or None
        Ask the autopilot to send each message at this rate (``None``: leave the rates alone).
    heartbeat_timeout : float
        How long to wait for the vehicle's first HEARTBEAT (s).
    idle_timeout : float
        Stop (``stopped_by="timeout"``) when no wanted message arrives for this long (s).
    tlog : str or Path, optional
        Also save every received message to this MAVLink ``.tlog`` (read it with :func:`read_tlog`).
    progress : bool
        Show a progress bar (tqdm; in a notebook a widget).

    Returns
    -------
    MavlinkRecording

    Raises
    ------
    ValueError
        For a bad ``duration``, ``count`` or ``rate_hz``, an unknown message name.
    TimeoutError
        If no heartbeat arrives, with what to check.
    """
    mavutil = _mavutil()

    if duration is not None and not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if count is not None and (int(count) != count or count < 1):
        raise ValueError(f"count must be a positive integer, got {count!r}")
    if rate_hz is not None and not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be positive (or None to keep the vehicle's rates), got {rate_hz!r}")
    types = tuple(messages)
    unknown = [t for t in types if not hasattr(mavutil.mavlink, f"MAVLINK_MSG_ID_{t}")]
    if unknown:
        raise ValueError(f"unknown MAVLink message(s) {unknown}; e.g. {list(STANDARD_MESSAGES)}")
    conn = mavutil.mavlink_connection(device, baud=baud, source_system=255, source_component=190)
    tlog_file = None
    try:
        if tlog is not None:
            tlog_file = open(tlog, "wb")
        hb = conn.wait_heartbeat(timeout=heartbeat_timeout)
        if hb is None:
            raise TimeoutError(
                f"no HEARTBEAT from {device} within {heartbeat_timeout} s. Check: the cable or radio; that "
                "QGroundControl / Mission Planner / MAVProxy are closed (they hold the port); the baud "
                f"rate ({baud}) against SERIALn_BAUD for a radio; for UDP that the vehicle sends to this port")
        if rate_hz is not None:
            _request_streams(conn, types, rate_hz)
        msgs, stopped_by, counts = _collect(conn, types, count=count, duration=duration, progress=progress,
                                            stop_time=True, source=device, idle_timeout=idle_timeout,
                                            tlog_file=tlog_file)
    finally:
        if tlog_file is not None:
            tlog_file.close()
        conn.close()
    return MavlinkRecording(messages=msgs, source=str(device), stopped_by=stopped_by,
                            sysid=conn.target_system, counts=counts)


# ---- a simulated vehicle ---------------------------------------------------------------------------

def simulate_vehicle(port: int, *, duration: float = 5.0, rate_hz: float = 50.0, max_messages: int = 100_000,
                     host: str = "127.0.0.1", rng: np.random.Generator | None = None,
                     temp_c: float = 35.0, requests: list | None = None) -> int:
    """A resting, level vehicle that sends MAVLink over UDP to ``host:port`` for ``duration`` seconds.

    It sends HEARTBEAT at 1 Hz and, at ``rate_hz``, ``RAW_IMU`` (mG / mrad/s / mgauss, as
    ArduPilot), ``SCALED_IMU``, ``HIGHRES_IMU``, ``SCALED_PRESSURE`` (about 1013 hPa),
    ``GPS_RAW_INT`` (5 Hz, a 3-D fix at Beihang) and ``DISTANCE_SENSOR`` (10 Hz, 1.2 m down).
    The accelerometer reads ``(0.05, −0.02, −g)`` m/s² plus white noise (0.02 m/s²), the
    gyroscope a bias ``(0.002, −0.001, 0.0005)`` rad/s plus noise. It stops by itself after
    ``duration`` s or ``max_messages`` messages; ``host`` must be a loopback address.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws the sensors' noise (required).
    requests : list, optional
        If given, the ``COMMAND_LONG`` and ``REQUEST_DATA_STREAM`` messages it receives are appended.

    Returns
    -------
    int
        The number of messages sent.
    """
    mavutil = _mavutil()

    if not host.startswith("127."):
        raise ValueError(f"the simulated vehicle only talks to the loopback address 127.x.x.x, not {host!r}")
    if not (0 < duration <= 600):
        raise ValueError(f"duration must be between 0 and 600 s, got {duration!r}")
    if rng is None:
        raise ValueError("pass rng=np.random.default_rng(seed): the simulated sensors' noise is random")
    conn = mavutil.mavlink_connection(f"udpout:{host}:{port}", source_system=1, source_component=1)
    mav = conn.mav
    g = G0
    acc_true = np.array([0.05, -0.02, -g])
    gyro_bias = np.array([0.002, -0.001, 0.0005])
    mag_true = np.array([0.30, -0.03, 0.45])      # gauss, FRD, roughly Beijing
    t_start = time.monotonic()
    sent = 0
    k = 0
    next_hb = 0.0
    try:
        while sent < max_messages:
            now = time.monotonic() - t_start
            if now >= duration:
                break
            boot_ms = int(now * 1e3)
            if now >= next_hb:
                mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                   0, 0, mavutil.mavlink.MAV_STATE_STANDBY)
                next_hb += 1.0
                sent += 1
            a = acc_true + 0.02 * rng.standard_normal(3)
            w = gyro_bias + 0.001 * rng.standard_normal(3)
            m = mag_true + 0.002 * rng.standard_normal(3)
            temp = temp_c + 0.05 * rng.standard_normal()
            a_mg = np.round(a / g * 1e3).astype(int)
            w_mr = np.round(w * 1e3).astype(int)
            m_mg = np.round(m * 1e3).astype(int)
            mav.raw_imu_send(int(now * 1e6), *a_mg, *w_mr, *m_mg, 0, int(temp * 100))
            mav.scaled_imu_send(boot_ms, *a_mg, *w_mr, *m_mg, int(temp * 100))
            p_hpa = 1013.25 + 0.01 * rng.standard_normal()
            mav.highres_imu_send(int(now * 1e6), *a, *w, *m, p_hpa, 0.0, 0.0, temp, 0x1FFF)
            mav.scaled_pressure_send(boot_ms, p_hpa, 0.0, int(temp * 100))
            sent += 4
            if k % max(1, int(rate_hz / 10)) == 0:
                mav.distance_sensor_send(boot_ms, 20, 700, int(round(120 + rng.standard_normal())),
                                         mavutil.mavlink.MAV_DISTANCE_SENSOR_ULTRASOUND, 0,
                                         mavutil.mavlink.MAV_SENSOR_ROTATION_PITCH_270, 0)
                sent += 1
            if k % max(1, int(rate_hz / 5)) == 0:
                mav.gps_raw_int_send(int(now * 1e6), 3, int(39.9800 * 1e7), int(116.3400 * 1e7), 50_000,
                                     90, 150, 3, 0, 12)
                sent += 1
            if requests is not None:
                while (r := conn.recv_match(blocking=False)) is not None:
                    if r.get_type() in ("COMMAND_LONG", "REQUEST_DATA_STREAM"):
                        requests.append(r)
            k += 1
            time.sleep(max(0.0, k / rate_hz - (time.monotonic() - t_start)))
    finally:
        conn.close()
    return sent

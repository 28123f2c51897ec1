"""Reading RINEX observation and navigation files and SP3 orbits (helpers of :mod:`mcsensors.gnss`).

RINEX 2 navigation files are read with georinex. Observation files are read here, by a
small reader of the RINEX 2.10/2.11 format, for one reason: georinex 1.16.2
converts the epoch time tag through a binary float and truncates some of them
by a millisecond (``29.9990000`` s becomes 29.998 s). The time tag is the
receive time the whole fix hangs on: a millisecond moves every satellite by a
few metres along its orbit and the fix by about 0.7 m. This reader keeps the
tag exactly as written (integer nanoseconds). ``tests/lib/test_gnss.py`` checks
that both readers agree on every observation value and that only the times
differ.

Times are GPS time: the GPS week and seconds of that week (``tow``). GPS time
has no leap seconds, and RINEX 2 observation files from GPS receivers carry GPS
time unless the header says otherwise.

RINEX 3.0x and 4.0x files (mixed constellations: GPS ``G``, BeiDou ``C``,
Galileo ``E``, GLONASS ``R``, …) are read here too, observation and navigation,
plain, gzip (``.gz``), zip (one member), Unix-compressed (``.Z``) or
Hatanaka-compressed (``.crx``, through the maintained ``hatanaka`` package). georinex
reads the same files but takes about 15 s for one hour of TLSE observations and
40 s for the day's mixed navigation file (this reader: well under a second),
and it keeps one record per satellite and epoch, dropping the second Galileo
message (F/NAV) of an epoch. Times of navigation records are converted to GPS
time: BeiDou time (BDT) is GPS time − 14 s, BDT week = GPS week − 1356; Galileo
system time is aligned with GPS time (to a few ns). ``tests/lib/test_gnss.py``
checks every value against georinex.
"""

from __future__ import annotations

import datetime as _dt
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["RinexObservations", "BroadcastEphemerides", "PreciseOrbits", "read_obs", "read_nav", "read_sp3",
           "gps_week_tow", "read_text", "SECONDS_PER_WEEK", "BDT_MINUS_GPST", "BDT_WEEK_OFFSET"]

SECONDS_PER_WEEK = 604800.0
_GPS_EPOCH = _dt.date(1980, 1, 6)
#: BeiDou time minus GPS time (s): BDT started on 2006-01-01 00:00:00 UTC, 14 leap seconds after GPS time.
BDT_MINUS_GPST = -14.0
#: GPS week number of BDT week 0.
BDT_WEEK_OFFSET = 1356
#: Systems whose RINEX 3 navigation records are Keplerian ephemerides read here.
_KEPLER_SYSTEMS = ("G", "C", "E")


def read_text(path) -> str:
    """The text of a file, uncompressing ``.gz``, ``.zip`` (one member), ``.Z`` and Hatanaka ``.crx``/``.??d``.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> read_text(datasets.load_tlse_2022().obs)[:20].strip()
    '3.05'
    """
    return _read_bytes(path).decode("ascii", errors="replace")


def _read_bytes(path) -> bytes:
    """The bytes of a file, uncompressed (see :func:`read_text`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist")
    raw = path.read_bytes()
    name = path.name.lower()
    # (the decompressors are imported when a file needs them: a program reading plain files starts sooner)
    if raw[:2] == b"\x1f\x8b":
        import gzip

        raw = gzip.decompress(raw)
    elif raw[:4] == b"PK\x03\x04":
        import io
        import zipfile

        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            members = [m for m in z.namelist() if not m.endswith("/")]
            if len(members) != 1:
                raise ValueError(f"{path} holds {len(members)} files; unzip it and pass the RINEX file")
            raw = z.read(members[0])
            name = members[0].lower()
    elif raw[:2] == b"\x1f\x9d":
        import ncompress

        raw = ncompress.decompress(raw)
    for suffix in (".gz", ".z", ".zip"):
        name = name.removesuffix(suffix)
    if raw[:200].lstrip()[:20].startswith(b"1.0") and b"CRINEX" in raw[:80] or name.endswith(".crx") \
            or (len(name) > 3 and name[-1] == "d" and name[-4] == "." and name[-3:-1].isdigit()):
        import hatanaka

        raw = hatanaka.decompress(raw)
    return raw


def gps_week_tow(year: int, month: int, day: int, hour: int, minute: int, second_ns: int):
    """GPS week and seconds of week of a calendar time in GPS time (seconds as integer ns).

    Examples
    --------
    >>> gps_week_tow(2005, 4, 2, 0, 0, 29_999_000_000)
    (1316, 518429.999)
    """
    days = (_dt.date(year, month, day) - _GPS_EPOCH).days
    week, dow = divmod(days, 7)
    ns = ((dow * 24 + hour) * 60 + minute) * 60 * 10**9 + second_ns
    return int(week), ns / 1e9


def _seconds_ns(text: str) -> int:
    """``'29.9990000'`` -> 29_999_000_000, without passing through a binary float."""
    text = text.strip()
    whole, _, frac = text.partition(".")
    return int(whole or 0) * 10**9 + int((frac + "000000000")[:9])


def _year4(yy: int) -> int:
    # RINEX 2: two-digit years 80-99 are 1980-1999, 00-79 are 2000-2079.
    return yy + (1900 if yy >= 80 else 2000) if yy < 100 else yy


@dataclass
class RinexObservations:
    """The content of a RINEX observation file: GPS only for RINEX 2, every system for RINEX 3 and 4.

    Attributes
    ----------
    path : Path
    marker : str
        MARKER NAME from the header (the station).
    approx_position : ndarray, shape (3,)
        APPROX POSITION XYZ (ECEF, m).
    obs_types : tuple of str
        Observables in file order (``"L1", "C1", "L2", "P2"``, …).
    prns : ndarray of int, shape (S,)
        Satellite numbers within their system (GPS only in RINEX 2: sorted PRNs).
    week : int
        GPS week of the first epoch.
    tow : ndarray, shape (M,)
        Time tags in seconds of GPS week ``week`` (exact to the nanosecond the
        file gives; they may exceed 604800 if the file crosses a week).
    data : dict of str to ndarray, shape (M, S)
        One array per observable, NaN where the satellite was not observed.
    time_tags : list of str
        The epoch lines' seconds field exactly as written, for checking.
    interval : float or None
        INTERVAL from the header (s).
    sats : ndarray of str, shape (S,)
        Satellite identifiers ``"G01"``, ``"C05"``, ``"E11"``, …, sorted (system, then number).
    systems : ndarray of str, shape (S,)
        The system letter of each satellite (``G`` GPS, ``C`` BeiDou, ``E`` Galileo, ``R`` GLONASS, …).
    obs_types_by_system : dict of str to tuple of str
        The header's observation codes per system (RINEX 3: ``{"G": ("C1C", "L1C", …), …}``).
    version : str
        RINEX version of the file.
    antenna_delta_hen : ndarray, shape (3,)
        ANTENNA: DELTA H/E/N (m): the antenna reference point above the marker.
    codes_read : dict of str to tuple of str, optional
        When the file was read with ``read_obs(codes=...)``: the systems and observables read
        (``data`` holds only those, ``sats`` only those systems' satellites); None: everything.
    """

    path: Path
    marker: str
    approx_position: np.ndarray
    obs_types: tuple
    prns: np.ndarray
    week: int
    tow: np.ndarray
    data: dict
    time_tags: list = field(repr=False)
    interval: float | None = None
    sats: np.ndarray = None
    systems: np.ndarray = None
    obs_types_by_system: dict = None
    version: str = "2"
    antenna_delta_hen: np.ndarray = None
    codes_read: dict = None

    def __post_init__(self):
        if self.sats is None:
            self.sats = np.array([f"G{p:02d}" for p in self.prns])
        if self.systems is None:
            self.systems = np.array([s[0] for s in self.sats])
        if self.obs_types_by_system is None:
            self.obs_types_by_system = {"G": tuple(self.obs_types)}
        if self.antenna_delta_hen is None:
            self.antenna_delta_hen = np.zeros(3)

    def __getitem__(self, obs_type: str) -> np.ndarray:
        try:
            return self.data[obs_type]
        except KeyError:
            if self.codes_read is not None and obs_type in self.obs_types:
                raise KeyError(f"{obs_type!r} was not read (read_obs(codes={self.codes_read!r})); read "
                               f"{self.path.name} without codes= for every observable") from None
            raise KeyError(f"{self.path.name} has no {obs_type!r} observations; it has "
                           f"{', '.join(self.obs_types)}") from None

    @property
    def datetimes(self) -> np.ndarray:
        """Time tags as ``numpy.datetime64[ns]`` (GPS time scale, no leap seconds)."""
        base = np.datetime64("1980-01-06T00:00:00", "ns") + np.timedelta64(self.week * 7, "D")
        return base + np.round(self.tow * 1e9).astype("int64").astype("timedelta64[ns]")


def read_obs(path, *, codes=None) -> RinexObservations:
    """Read a RINEX observation file (2.10/2.11: GPS; 3.0x/4.0x: all systems), keeping time tags exact.

    Parameters
    ----------
    path : path
    codes : dict of str to str or sequence of str, optional
        RINEX 3/4 only: read only these systems and, of each, these observables, e.g.
        ``{"G": "C1C", "C": "C2I", "E": ["C1X", "C5X"]}`` (what a single-frequency fix needs;
        the other values are never converted, and the header still lists every observable).
        Codes the file does not have are left out. Default: everything. RINEX 2 files are
        always read whole.

    Raises
    ------
    ValueError
        If the file is not a RINEX 2 observation file, or holds no GPS epochs; if ``codes``
        is not a dict of system letters to observation codes.
    FileNotFoundError
        If it does not exist.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> obs = read_obs(datasets.load_geonet_2005().obs["3040"])
    >>> obs.marker, obs["C1"].shape, obs.time_tags[13], f"{obs.tow[13] - 518400:.3f}"
    ('3040', (120, 12), '29.9990000', '389.999')
    """
    codes = _codes_selection(codes)
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"RINEX observation file {path} does not exist")
    lines = read_text(path).splitlines()
    if not lines or "RINEX VERSION" not in lines[0]:
        raise ValueError(f"{path} is not a RINEX file (its first line has no 'RINEX VERSION / TYPE')")
    version = lines[0][:9].strip()
    kind = lines[0][20:21]
    if kind != "O":
        raise ValueError(f"{path} is RINEX {version} type {kind!r}, not an observation file (type 'O')")
    if version[:1] in ("3", "4"):
        return _read_obs3(path, lines, version, codes)
    if not version.startswith("2"):
        raise ValueError(f"{path} is RINEX {version}; this reader takes RINEX 2.10/2.11, 3.0x and 4.0x "
                         "observation files. Convert others with RTKLIB's convbin or gfzrnx.")
    marker, approx, types, interval, system, n_types = path.stem, np.full(3, np.nan), [], None, "G", -1
    delta = np.zeros(3)
    i = 0
    for i, line in enumerate(lines):
        label = line[60:].strip()
        if label == "END OF HEADER":
            break
        if label == "RINEX VERSION / TYPE":
            system = line[40:41].strip() or "G"
        elif label == "MARKER NAME":
            marker = line[:60].strip() or marker
        elif label == "APPROX POSITION XYZ":
            approx = np.array([float(line[k:k + 14]) for k in (0, 14, 28)])
        elif label == "# / TYPES OF OBSERV":
            if line[:6].strip():
                n_types = int(line[:6])
            types += [line[10 + 6 * k:12 + 6 * k].strip() for k in range(9)
                      if line[10 + 6 * k:12 + 6 * k].strip()]
        elif label == "INTERVAL":
            interval = float(line[:10])
        elif label == "ANTENNA: DELTA H/E/N":
            delta = np.array([float(line[k:k + 14]) for k in (0, 14, 28)])
    else:
        raise ValueError(f"{path}: no END OF HEADER line")
    if not types or len(types) != n_types:
        raise ValueError(f"{path}: the header lists {len(types)} observation types, not the announced count")
    if system not in ("G", "M"):
        raise ValueError(f"{path} holds satellite system {system!r}; only GPS ('G') is supported")
    n_lines_per_sat = (len(types) + 4) // 5

    epochs, tags, rows = [], [], []
    i += 1
    n = len(lines)
    while i < n:
        line = lines[i]
        if not line.strip():
            i += 1
            continue
        flag = int(line[26:29] or 0)
        count = int(line[29:32])
        if flag > 1:
            # 2-5: `count` header-type lines follow; 6: cycle-slip records (satellite list and
            # observations, like an epoch). Neither is an observation epoch.
            i += 1 + (count if flag != 6 else (count - 1) // 12 + count * n_lines_per_sat)
            continue
        sats = []
        sat_text = line[32:68]
        extra = 0
        while len(sats) < count:
            if len(sats) and len(sats) % 12 == 0:
                extra += 1
                sat_text = lines[i + extra][32:68]
            k = len(sats) % 12
            sats.append(sat_text[3 * k:3 * k + 3])
        yy, mo, dd, hh, mi = (int(line[s:s + 3]) for s in (0, 3, 6, 9, 12))
        week, tow = gps_week_tow(_year4(yy), mo, dd, hh, mi, _seconds_ns(line[15:26]))
        tags.append(line[15:26].strip())
        i += 1 + extra
        values = {}
        for s in sats:
            block = lines[i:i + n_lines_per_sat]
            i += n_lines_per_sat
            vals = []
            for k in range(len(types)):
                rec = block[k // 5] if k // 5 < len(block) else ""
                f = rec[16 * (k % 5):16 * (k % 5) + 14]
                vals.append(float(f) if f.strip() else np.nan)
            sys_char = s[0] if s[0] != " " else "G"
            if sys_char == "G":
                values[int(s[1:])] = vals
        epochs.append((week, tow))
        rows.append(values)
    if not epochs:
        raise ValueError(f"{path} holds no observation epochs")
    prns = np.array(sorted({p for r in rows for p in r}), dtype=int)
    if prns.size == 0:
        raise ValueError(f"{path} holds no GPS observations")
    col = {p: j for j, p in enumerate(prns)}
    week0 = epochs[0][0]
    tow_arr = np.array([t + (w - week0) * SECONDS_PER_WEEK for w, t in epochs])
    cube = np.full((len(rows), len(prns), len(types)), np.nan)
    for m, r in enumerate(rows):
        for p, vals in r.items():
            cube[m, col[p]] = vals
    data = {t: cube[:, :, k].copy() for k, t in enumerate(types)}
    return RinexObservations(path=path, marker=marker, approx_position=approx, obs_types=tuple(types),
                             prns=prns, week=int(week0), tow=tow_arr, data=data, time_tags=tags,
                             interval=interval, version=version, antenna_delta_hen=delta)


def _codes_selection(codes):
    """``read_obs``'s ``codes``, checked: {system letter: tuple of three-character codes} or None."""
    if codes is None:
        return None
    example = "codes={'G': 'C1C', 'C': 'C2I', 'E': ['C1X', 'C5X']}"
    if not isinstance(codes, dict) or not codes:
        raise ValueError(f"codes must be a dict of system letters to observation codes, e.g. {example}; got {codes!r}")
    out = {}
    for sysc, c in codes.items():
        if not isinstance(sysc, str) or len(sysc) != 1 or not sysc.isalpha():
            raise ValueError(f"codes keys must be system letters such as 'G', 'C', 'E'; got {sysc!r} ({example})")
        cs = (c,) if isinstance(c, str) else c
        try:
            cs = tuple(cs)
        except TypeError:
            cs = None
        if not cs or not all(isinstance(k, str) and len(k) == 3 for k in cs):
            raise ValueError(f"codes[{sysc!r}] must be a RINEX 3 observation code such as 'C1C' or a list of them; "
                             f"got {c!r} ({example})")
        out[sysc.upper()] = tuple(dict.fromkeys(cs))
    return out


def _read_obs3(path: Path, lines: list, version: str, wanted=None) -> RinexObservations:
    """RINEX 3.0x / 4.0x observation file, every system (the epoch lines start with ``>``).

    ``wanted`` ({system: codes}, from :func:`_codes_selection`): only those systems and observables.
    """
    marker, approx, interval, delta = path.name.split(".")[0][:4], np.full(3, np.nan), None, np.zeros(3)
    types: dict[str, list] = {}
    counts: dict[str, int] = {}
    time_system = "GPS"
    current = None
    i = 0
    for i, line in enumerate(lines):
        label = line[60:].strip()
        if label == "END OF HEADER":
            break
        if label == "MARKER NAME":
            marker = line[:60].strip() or marker
        elif label == "APPROX POSITION XYZ":
            approx = np.array([float(line[k:k + 14]) for k in (0, 14, 28)])
        elif label == "ANTENNA: DELTA H/E/N":
            delta = np.array([float(line[k:k + 14]) for k in (0, 14, 28)])
        elif label == "SYS / # / OBS TYPES":
            if line[0] != " ":
                current = line[0]
                counts[current] = int(line[3:6])
                types[current] = []
            if current is None:
                raise ValueError(f"{path}: a SYS / # / OBS TYPES continuation line without a system")
            types[current] += line[7:58].split()
        elif label == "INTERVAL":
            interval = float(line[:10])
        elif label == "TIME OF FIRST OBS":
            time_system = line[48:51].strip() or time_system
    else:
        raise ValueError(f"{path}: no END OF HEADER line")
    for sysc, codes in types.items():
        if len(codes) != counts[sysc]:
            raise ValueError(f"{path}: system {sysc} announces {counts[sysc]} observation types and lists "
                             f"{len(codes)}")
    if not types:
        raise ValueError(f"{path}: the header has no SYS / # / OBS TYPES lines")
    if time_system not in ("GPS", ""):
        raise ValueError(f"{path} is in time system {time_system!r}; only GPS time (GPS) is supported")
    all_codes = list(dict.fromkeys(c for codes in types.values() for c in codes))
    # the observables converted: every one, or those asked for (positions in the record, in the cube)
    if wanted is None:
        read = {sysc: list(range(len(codes))) for sysc, codes in types.items()}
        cube_codes = all_codes
    else:
        read = {sysc: [k for k, c in enumerate(codes) if c in wanted[sysc]]
                for sysc, codes in types.items() if sysc in wanted}
        cube_codes = list(dict.fromkeys(types[sysc][k] for sysc, ks in read.items() for k in ks))
    slot = {sysc: [cube_codes.index(types[sysc][k]) for k in ks] for sysc, ks in read.items()}
    epochs, tags = [], []
    rec_lines, rec_epoch = [], []                        # every satellite record and its epoch's index
    width = {sysc: 16 * len(codes) for sysc, codes in types.items()}
    i += 1
    n = len(lines)
    while i < n:
        line = lines[i]
        if not line.startswith(">"):
            i += 1
            continue
        flag = int(line[31:32] or 0)
        count = int(line[32:35])
        if flag > 1:
            # 2-5: `count` header-type lines follow; 6: cycle-slip records, one line per satellite.
            i += 1 + count
            continue
        yy, mo, dd, hh, mi = int(line[2:6]), int(line[7:9]), int(line[10:12]), int(line[13:15]), int(line[16:18])
        sec = line[18:29]
        week, tow = gps_week_tow(yy, mo, dd, hh, mi, _seconds_ns(sec))
        tags.append(sec.strip())
        block = lines[i + 1:i + 1 + count]
        rec_lines += block
        rec_epoch += [len(epochs)] * len(block)
        i += 1 + count
        epochs.append((week, tow))
    if not epochs:
        raise ValueError(f"{path} holds no observation epochs")
    # per system: epoch index, satellite, the record's text padded to the system's width
    letters = np.array([r[:1] for r in rec_lines], dtype="<U1")
    rec_epoch = np.array(rec_epoch, dtype=int)
    recs = {}
    for sysc in read:
        w = width[sysc]
        idx = np.flatnonzero(letters == sysc).tolist()
        recs[sysc] = (rec_epoch[idx], [rec_lines[k][:3].replace(" ", "0") for k in idx],
                      [rec_lines[k][3:3 + w].ljust(w) for k in idx])
    sats = np.array(sorted({s_ for r in recs.values() for s_ in r[1]}), dtype="<U3")
    if sats.size == 0:
        raise ValueError(f"{path} holds no observations")
    col = {p: j for j, p in enumerate(sats)}
    week0 = epochs[0][0]
    tow_arr = np.array([t + (w - week0) * SECONDS_PER_WEEK for w, t in epochs])
    cube = np.full((len(epochs), len(sats), len(cube_codes)), np.nan)
    for sysc, (ms, ss, texts) in recs.items():
        if not len(ms) or not read[sysc]:
            continue
        k = len(types[sysc])
        # each observation: 14 characters of value, then the LLI and signal-strength flags
        u = np.frombuffer("".join(texts).encode("ascii", "replace"), dtype=np.uint8).reshape(len(ms), k, 16)
        if len(read[sysc]) < k:
            u = u[:, read[sysc], :]
        try:
            vals = _obs_values(u.reshape(-1, 16)).reshape(len(ms), len(read[sysc]))
        except ValueError as e:
            raise ValueError(f"{path}: an observation of system {sysc} is not a number ({e})") from None
        cube[ms[:, None], np.array([col[x] for x in ss])[:, None], np.array(slot[sysc])[None, :]] = vals
    data = {t: cube[:, :, k].copy() for k, t in enumerate(cube_codes)}
    return RinexObservations(path=path, marker=marker, approx_position=approx, obs_types=tuple(all_codes),
                             prns=np.array([int(s[1:]) for s in sats]), week=int(week0), tow=tow_arr, data=data,
                             time_tags=tags, interval=interval, sats=sats,
                             systems=np.array([s[0] for s in sats]),
                             obs_types_by_system={k: tuple(v) for k, v in types.items()}, version=version,
                             antenna_delta_hen=delta,
                             codes_read=None if wanted is None else {k: tuple(v) for k, v in wanted.items()})


def _obs_values(table: np.ndarray) -> np.ndarray:
    """RINEX observation values of a (N, 16) byte table of fields (F14.3, then the two flags); blank: NaN.

    Only the fields that hold a value are converted (a third of a mixed file's are blank).
    """
    words = np.ascontiguousarray(table).view(np.uint64)                 # (N, 2): 16 bytes as two words
    spaces = np.frombuffer(b" " * 8, np.uint64)[0]
    six = np.frombuffer(b" " * 6 + b"\0\0", np.uint64)[0]              # the value's last 6 characters
    given = ~((words[:, 0] == spaces) & ((words[:, 1] & np.frombuffer(b"\xff" * 6 + b"\0\0", np.uint64)[0]) == six))
    out = np.full(len(table), np.nan)
    try:
        # (numpy's conversion skips the blanks around a number, as float() does)
        out[given] = np.ascontiguousarray(table[given, :14]).view("S14").ravel().astype(float)
    except ValueError:          # blanks other than spaces, or not a number: the strict path decides
        f = np.char.strip(np.ascontiguousarray(table[:, :14]).view("S14").ravel())
        out = np.where(f == b"", b"nan", f).astype(float)
    return out


# ---- navigation -----------------------------------------------------------------------------

#: Fields of a GPS broadcast ephemeris, as georinex names them.
_EPH_FIELDS = ("SVclockBias", "SVclockDrift", "SVclockDriftRate", "IODE", "Crs", "DeltaN", "M0", "Cuc",
               "Eccentricity", "Cus", "sqrtA", "Toe", "Cic", "Omega0", "Cis", "Io", "Crc", "omega",
               "OmegaDot", "IDOT", "GPSWeek", "SVacc", "health", "TGD", "IODC")


@dataclass
class BroadcastEphemerides:
    """Broadcast ephemerides of a navigation file, one entry per record (GPS, BeiDou, Galileo).

    ``prn`` ``(K,)``; ``toc``, ``toe`` seconds of GPS week ``week`` in GPS time
    (continued past 604800 if needed; BeiDou's converted from BDT, +14 s);
    ``toe_sow`` the record's own toe (seconds of the system's week, BDT for BeiDou);
    the rest are arrays ``(K,)`` named as in IS-GPS-200
    (``af0 af1 af2 crs dn m0 cuc e cus sqrt_a cic omega0 cis i0 crc omega
    omega_dot idot tgd health iode sv_accuracy``, SI units and radians).
    ``alpha``, ``beta``: the GPS Klobuchar coefficients of the header (NaN if absent).

    Multi-system files add: ``sat`` ``(K,)`` identifiers (``"C05"``), ``system``
    ``(K,)`` letters; ``tgd`` is GPS ``T_GD``, BeiDou ``T_GD1`` (B1I) or Galileo
    ``BGD(E1, E5a)``, ``tgd2`` BeiDou ``T_GD2`` (B2I) or Galileo ``BGD(E1, E5b)``;
    ``data_source`` Galileo's data-source bits (1: I/NAV E1-B, 2: F/NAV, 4: I/NAV E5b);
    ``bds_alpha``, ``bds_beta`` BeiDou's Klobuchar-type coefficients (BDSA/BDSB, the first set
    of the header; ``bds_iono_hourly`` (24, 8) all sets by hour of the day, NaN where absent);
    ``gal_ai`` Galileo's NeQuick ``a_i0, a_i1, a_i2``.
    """

    path: Path
    prn: np.ndarray
    week: int
    toc: np.ndarray
    toe: np.ndarray
    toe_sow: np.ndarray
    af0: np.ndarray
    af1: np.ndarray
    af2: np.ndarray
    iode: np.ndarray
    crs: np.ndarray
    dn: np.ndarray
    m0: np.ndarray
    cuc: np.ndarray
    e: np.ndarray
    cus: np.ndarray
    sqrt_a: np.ndarray
    cic: np.ndarray
    omega0: np.ndarray
    cis: np.ndarray
    i0: np.ndarray
    crc: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    idot: np.ndarray
    tgd: np.ndarray
    health: np.ndarray
    sv_accuracy: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    sat: np.ndarray = None
    system: np.ndarray = None
    tgd2: np.ndarray = None
    data_source: np.ndarray = None
    bds_alpha: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    bds_beta: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    bds_iono_hourly: np.ndarray = field(default_factory=lambda: np.full((24, 8), np.nan))
    gal_ai: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    version: str = "2"

    def __post_init__(self):
        if self.sat is None:
            self.sat = np.array([f"G{p:02d}" for p in self.prn], dtype="<U3")
        if self.system is None:
            self.system = np.array([s[0] for s in self.sat], dtype="<U1")
        if self.tgd2 is None:
            self.tgd2 = np.full(len(self.prn), np.nan)
        if self.data_source is None:
            self.data_source = np.zeros(len(self.prn), dtype=int)

    def __len__(self) -> int:
        return len(self.prn)

    @property
    def time_span(self) -> tuple[float, float]:
        """First and last ``toe`` (seconds of week ``week``)."""
        return float(self.toe.min()), float(self.toe.max())


def read_nav(path, *, systems: str | None = None, span=None) -> BroadcastEphemerides:
    """Read a navigation file: RINEX 2 GPS (with georinex) or RINEX 3/4 mixed (GPS, BeiDou, Galileo; own reader).

    GLONASS, SBAS, QZSS and NavIC records of mixed files are skipped (GLONASS
    broadcasts a state vector, not Keplerian elements).

    Parameters
    ----------
    path : path
    systems : str, optional
        Keep only the records of these systems (``"G"``, ``"GC"``, ``"GEC"``, …); default all.
    span : (start, end), optional
        Keep only the records whose reference time ``toe`` (GPS time) lies in this closed
        interval; ``start`` and ``end`` are anything :class:`numpy.datetime64` takes
        (``"2022-01-01T00:00"``, ``datetime.datetime``). Default: every record.

    The records left out are recognised by their epoch line, system letter and toe
    field, and their other 29 numbers are never converted: a day's mixed file is read
    several times faster for an hour of observations. Kept records are the same
    numbers as in a full read, on the same GPS week ``week`` (that of the whole
    file), so fixes computed from them are identical as long as the span covers every
    ``toe`` the fix may use (:func:`mcsensors.gnss.prepare_epochs` reads with the
    observations' span widened by the two hours an ephemeris is used for).

    Raises
    ------
    ValueError
        If it cannot be read or it holds no GPS (RINEX 2) or no GPS/BeiDou/Galileo ephemeris
        (within ``span``, of ``systems``); if ``systems`` or ``span`` is not valid.

    Examples
    --------
    >>> from mcsensors import datasets
    >>> nav = read_nav(datasets.load_geonet_2005().nav["0759"])
    >>> len(nav), nav.week, nav.alpha.tolist()
    (162, 1316, [1.118e-08, 1.49e-08, -5.96e-08, -5.96e-08])
    """
    systems, span = _nav_selection(systems, span)
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"RINEX navigation file {path} does not exist")
    raw = _read_bytes(path)
    head = raw[:81].decode("ascii", errors="replace")
    if "RINEX VERSION" in head and head[:9].strip()[:1] in ("3", "4"):
        if head[20:21] != "N":
            raise ValueError(f"{path} is RINEX {head[:9].strip()} type {head[20:21]!r}, not a navigation file "
                             "(type 'N')")
        return _read_nav3(path, raw, systems, span)
    if "RINEX VERSION" not in head or not head[:9].strip().startswith("2") or head[20:21] not in ("N", "G"):
        raise ValueError(f"{path} is not a RINEX 2 GPS navigation file (type 'N' in the first line)")
    if head[20:21] == "G":
        raise ValueError(f"{path} is a GLONASS navigation file; a GPS one (type 'N') is needed")
    import georinex         # (imported here: it takes seconds, and only RINEX 2 needs it)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            ds = georinex.load(path)
        except Exception as e:  # georinex raises many kinds
            raise ValueError(f"georinex could not read {path}: {e}") from e
    svs = [str(s) for s in ds.sv.values]
    times = ds.time.values
    table = {f: ds[f].values for f in _EPH_FIELDS if f in ds}
    missing = set(_EPH_FIELDS) - set(table)
    if missing:
        raise ValueError(f"{path}: georinex found no {', '.join(sorted(missing))}")
    ti, si = np.nonzero(np.isfinite(table["sqrtA"]))
    keep = np.array([svs[s].startswith("G") for s in si], dtype=bool)
    ti, si = ti[keep], si[keep]
    if len(ti) == 0:
        raise ValueError(f"{path} holds no GPS ephemeris")
    col = {f: v[ti, si] for f, v in table.items()}
    weeks = col["GPSWeek"].astype(int)
    week0 = int(weeks.min())
    # toc from the record's epoch (GPS time); toe from the record, both on week0's clock.
    toc_dt = times[ti].astype("datetime64[ns]")
    gps0 = np.datetime64("1980-01-06T00:00:00", "ns") + np.timedelta64(week0 * 7, "D")
    toc = (toc_dt - gps0).astype("int64") / 1e9
    toe = col["Toe"] + (weeks - week0) * SECONDS_PER_WEEK
    # The ephemeris week is the week of toe; a toe near the week start can belong to the next one.
    toe = np.where(toe - toc > SECONDS_PER_WEEK / 2, toe - SECONDS_PER_WEEK, toe)
    toe = np.where(toc - toe > SECONDS_PER_WEEK / 2, toe + SECONDS_PER_WEEK, toe)
    iono = np.asarray(ds.attrs.get("ionospheric_corr_GPS", np.full(8, np.nan)), dtype=float)
    if iono.size != 8:
        iono = np.full(8, np.nan)
    order = np.lexsort((toe, np.array([int(svs[s][1:]) for s in si])))
    prn = np.array([int(svs[s][1:]) for s in si])[order]
    g = {k: v[order] for k, v in col.items()}
    nav = BroadcastEphemerides(
        path=path, prn=prn, week=week0, toc=toc[order], toe=toe[order], toe_sow=g["Toe"],
        af0=g["SVclockBias"], af1=g["SVclockDrift"], af2=g["SVclockDriftRate"], iode=g["IODE"],
        crs=g["Crs"], dn=g["DeltaN"], m0=g["M0"], cuc=g["Cuc"], e=g["Eccentricity"], cus=g["Cus"],
        sqrt_a=g["sqrtA"], cic=g["Cic"], omega0=g["Omega0"], cis=g["Cis"], i0=g["Io"], crc=g["Crc"],
        omega=g["omega"], omega_dot=g["OmegaDot"], idot=g["IDOT"], tgd=g["TGD"], health=g["health"],
        sv_accuracy=g["SVacc"], alpha=iono[:4].copy(), beta=iono[4:].copy())
    if systems is None and span is None:
        return nav
    keep = _keep_records(nav.system, nav.toe, week0, systems, span)
    if not keep.any():
        raise ValueError(_no_records_message(path, systems, span))
    return _subset_records(nav, keep)


#: The per-record arrays of :class:`BroadcastEphemerides`.
_PER_RECORD = ("prn", "toc", "toe", "toe_sow", "af0", "af1", "af2", "iode", "crs", "dn", "m0", "cuc", "e", "cus",
               "sqrt_a", "cic", "omega0", "cis", "i0", "crc", "omega", "omega_dot", "idot", "tgd", "health",
               "sv_accuracy", "sat", "system", "tgd2", "data_source")


def _subset_records(nav: BroadcastEphemerides, keep) -> BroadcastEphemerides:
    """The records ``keep`` (mask or indices) of ``nav``, in their order; week and header values kept."""
    import dataclasses

    return dataclasses.replace(nav, **{k: getattr(nav, k)[keep] for k in _PER_RECORD})


def _nav_selection(systems, span):
    """``read_nav``'s ``systems`` and ``span``, checked: (letters or None, (start, end) datetime64[ns] or None)."""
    if systems is not None:
        if not isinstance(systems, str) or not systems.strip():
            raise ValueError(f"systems must be a string of system letters such as 'G', 'GC' or 'GEC', got {systems!r}")
        systems = "".join(dict.fromkeys(systems.strip().upper()))
        bad = [c for c in systems if c not in _KEPLER_SYSTEMS]
        if bad:
            raise ValueError(f"systems {bad} have no Keplerian records to read: use G (GPS), C (BeiDou) and "
                             f"E (Galileo), e.g. systems='GEC'")
    if span is not None:
        example = "span=('2022-01-01T00:00', '2022-01-01T01:00') (GPS time)"
        if isinstance(span, (str, bytes)) or not hasattr(span, "__len__") or len(span) != 2:
            raise ValueError(f"span must be a pair (start, end), e.g. {example}; got {span!r}")
        ends = []
        for t in span:
            if not isinstance(t, (str, _dt.date, np.datetime64)):
                raise ValueError(f"span times must be dates and times (str, datetime or numpy.datetime64), "
                                 f"e.g. {example}; got {t!r}")
            try:
                ends.append(np.datetime64(t, "ns"))
            except (TypeError, ValueError) as e:
                raise ValueError(f"span time {t!r} is not a date and time ({e}); e.g. {example}") from None
        if np.isnat(ends[0]) or np.isnat(ends[1]) or ends[1] < ends[0]:
            raise ValueError(f"span {span!r}: start and end must be times and the end not before the start, "
                             f"e.g. {example}")
        span = tuple(ends)
    return systems, span


def _keep_records(system, toe, week0, systems, span) -> np.ndarray:
    """Mask of the records of ``systems`` whose toe (s of GPS week ``week0``) is within ``span``."""
    keep = np.ones(len(system), bool) if systems is None else np.isin(system, list(systems))
    if span is not None:
        lo, hi = _span_seconds(span, week0)
        keep &= (toe >= lo) & (toe <= hi)
    return keep


def _span_seconds(span, week0):
    """The span's ends in seconds of GPS week ``week0``."""
    gps0 = np.datetime64("1980-01-06T00:00:00", "ns") + np.timedelta64(int(week0) * 7, "D")
    return tuple((w - gps0).astype("int64") / 1e9 for w in span)


def _no_records_message(path, systems, span) -> str:
    what = ", ".join(_SYSTEM_NAMES[c] for c in systems) if systems else "GPS, BeiDou or Galileo"
    when = f" with toe from {span[0]} to {span[1]} GPST" if span is not None else ""
    return (f"{path} holds no {what} ephemeris{when}; pass the systems and times of the observations "
            f"(or no systems/span to read every record)")


_SYSTEM_NAMES = {"G": "GPS", "C": "BeiDou", "E": "Galileo"}


def _f(text: str) -> float:
    text = text.strip()
    return float(text.replace("D", "E").replace("d", "e")) if text else np.nan


_HOURS = "ABCDEFGHIJKLMNOPQRSTUVWX"
_RECORD3 = r"^[GCE][ 0-9][0-9] [12][0-9]{3} "       # (compiled only when needed: the slower path)


def _read_nav3(path: Path, raw: bytes, systems=None, span=None) -> BroadcastEphemerides:
    """RINEX 3.0x / 4.0x navigation file: the Keplerian records of GPS, BeiDou and Galileo.

    ``systems``, ``span``: checked by :func:`_nav_selection`; records outside them are
    dropped before their numbers are converted.
    """
    hdr_end = raw.find(b"END OF HEADER")
    fast = None
    if raw[:9].strip().startswith(b"3") and hdr_end > 0:
        start_b = raw.index(b"\n", hdr_end) + 1
        fast = _fast_records3(raw, start_b)          # the body at once, when its lines are uniform
    if fast is not None:
        text = raw[:start_b].decode("ascii", errors="replace")
    else:
        text = raw.decode("ascii", errors="replace")
    lines = text.splitlines()
    version = lines[0][:9].strip()
    alpha = beta = np.full(4, np.nan)
    bds_hourly = np.full((24, 8), np.nan)
    bds_first = None
    gal_ai = np.full(3, np.nan)
    i = 0
    for i, line in enumerate(lines):
        label = line[60:].strip()
        if label == "END OF HEADER":
            break
        if label == "IONOSPHERIC CORR":
            kind = line[:4]
            vals = np.array([_f(line[5 + 12 * k:17 + 12 * k]) for k in range(4)])
            mark = line[54:55]
            if kind == "GPSA":
                alpha = vals
            elif kind == "GPSB":
                beta = vals
            elif kind == "GAL ":
                gal_ai = vals[:3]
            elif kind in ("BDSA", "BDSB"):
                h = _HOURS.find(mark) if mark.strip() else 0
                off = 0 if kind == "BDSA" else 4
                if h >= 0:
                    bds_hourly[h, off:off + 4] = vals
                if bds_first is None:
                    bds_first = np.full(8, np.nan)
                if np.isnan(bds_first[off]):
                    bds_first[off:off + 4] = vals
    else:
        raise ValueError(f"{path}: no END OF HEADER line")
    recs = []          # (sat, calendar tuple, 31 value fields)
    n = len(lines)
    i += 1
    v4 = version.startswith("4")
    if not v4:         # RINEX 3: find the GPS, BeiDou, Galileo records directly (GLONASS, SBAS… skipped unread)
        start = text.index("\n", text.index("END OF HEADER")) + 1
        if fast is None:
            for m in re.compile(_RECORD3, re.MULTILINE).finditer(text, start):
                block = [ln.rstrip("\r") for ln in text[m.start():m.start() + 800].split("\n", 8)[:8]]
                if all(ln[:4] == "    " for ln in block[1:]):
                    recs.append(_nav_record(block))
        n = 0          # (the line loop below is for RINEX 4)
    while i < n:
        line = lines[i]
        if v4:
            if not line.startswith(">"):
                i += 1
                continue
            parts = line[1:].split()
            j = i + 1
            while j < n and not lines[j].startswith(">"):
                j += 1
            if parts[:1] == ["EPH"] and len(parts) >= 3 and parts[1][0] in _KEPLER_SYSTEMS \
                    and parts[2] in ("LNAV", "D1", "D2", "INAV", "FNAV"):
                recs.append(_nav_record(lines[i + 1:j]))
            elif parts[:1] == ["ION"] and len(parts) >= 3 and parts[2] in ("LNAV", "D1", "D2", "D1D2"):
                blk = lines[i + 1:j]
                vals = [_f(blk[0][23 + 19 * k:42 + 19 * k]) for k in range(3)] if blk else []
                for ln in blk[1:]:
                    vals += [_f(ln[4 + 19 * k:23 + 19 * k]) for k in range(4)]
                vals = np.array(vals[:8])
                if vals.size == 8 and parts[1][0] == "G" and np.isnan(alpha).all():
                    alpha, beta = vals[:4], vals[4:]
                elif vals.size == 8 and parts[1][0] == "C" and bds_first is None:
                    bds_first = vals
            i = j
            continue
        if line[:1].strip() and line[:1] != " ":
            j = i + 1
            while j < n and lines[j][:1] == " ":
                j += 1
            if line[0] in _KEPLER_SYSTEMS:
                recs.append(_nav_record(lines[i:j]))
            i = j
        else:
            i += 1
    if fast is not None:
        sat, cal, table, starts = fast

        def fields_of(idx):
            return _fast_fields(table, starts[idx])

        def field_of(idx, k):
            # field k of the records: line (k + 1) // 4, column 4 + 19 × ((k + 1) % 4)
            ln, c = (k + 1) // 4, 4 + 19 * ((k + 1) % 4)
            return np.ascontiguousarray(table[starts[idx] + ln, c:c + 19]).tobytes()
    else:
        recs = [r for r in recs if r is not None]
        sat = np.array([r[0] for r in recs], dtype="<U3")
        cal = np.array([r[1] for r in recs], dtype=int).reshape(-1, 6)
        all_fields = np.frombuffer("".join(r[2] for r in recs).encode("ascii", "replace"), dtype="S589")

        def fields_of(idx):
            return all_fields[idx].tobytes()

        def field_of(idx, k):
            return all_fields[idx].view("S19").reshape(-1, 31)[:, k].tobytes()
    if len(sat) == 0:
        raise ValueError(f"{path} holds no GPS, BeiDou or Galileo ephemeris")
    system = sat.astype("<U1")
    # the record's epoch (toc) in its system's time; the week the times count from is the whole file's
    days = _days_since_gps_epoch(cal[:, 0], cal[:, 1], cal[:, 2])
    secs = cal[:, 3] * 3600.0 + cal[:, 4] * 60.0 + cal[:, 5]
    week0 = int((days // 7).min())
    if systems is not None or span is not None:
        keep = np.ones(len(sat), bool) if systems is None else np.isin(system, list(systems))
        if span is not None and keep.any():
            # Only toe (field 11) of the candidates is converted to decide, then the week (field 21)
            # of those whose toe can fall in the span: toe is toe_sow (GPS time) plus whole weeks.
            k = np.flatnonzero(keep)
            toe_sow = _numbers(path, field_of(k, 11))
            lo, hi = _span_seconds(span, week0)
            if hi - lo < SECONDS_PER_WEEK - 1.0:
                r = np.mod(toe_sow - np.where(system[k] == "C", BDT_MINUS_GPST, 0.0) - lo, SECONDS_PER_WEEK)
                near = (r <= hi - lo + 1e-3) | (r >= SECONDS_PER_WEEK - 1e-3)
                k, toe_sow = k[near], toe_sow[near]
            week_f = _numbers(path, field_of(k, 21))
            _, toe = _toc_toe(system[k], days[k], secs[k], toe_sow, week_f, week0)
            keep[:] = False
            keep[k] = (toe >= lo) & (toe <= hi)
        idx = np.flatnonzero(keep)
        if idx.size == 0:
            raise ValueError(_no_records_message(path, systems, span))
        sat, system, days, secs = sat[idx], system[idx], days[idx], secs[idx]
    else:
        idx = slice(None)
    # all values at once: 31 fixed-width fields of 19 characters per record
    v = _numbers(path, fields_of(idx)).reshape(len(sat), 31)
    toc, toe = _toc_toe(system, days, secs, v[:, 11], v[:, 21], week0)
    prn = (np.ascontiguousarray(sat, dtype="<U3").view(np.uint32).reshape(-1, 3)[:, 1:].astype(int) - 48) @ [10, 1]
    order = np.lexsort((toe, prn, system))
    v, sat, system, prn, toc, toe = v[order], sat[order], system[order], prn[order], toc[order], toe[order]
    src = np.where(system == "E", np.nan_to_num(v[:, 20]), 0).astype(int)
    if bds_first is None:
        bds_first = np.full(8, np.nan)
    return BroadcastEphemerides(
        path=path, prn=prn, week=week0, toc=toc, toe=toe, toe_sow=v[:, 11],
        af0=v[:, 0], af1=v[:, 1], af2=v[:, 2], iode=v[:, 3], crs=v[:, 4], dn=v[:, 5], m0=v[:, 6],
        cuc=v[:, 7], e=v[:, 8], cus=v[:, 9], sqrt_a=v[:, 10], cic=v[:, 12], omega0=v[:, 13], cis=v[:, 14],
        i0=v[:, 15], crc=v[:, 16], omega=v[:, 17], omega_dot=v[:, 18], idot=v[:, 19],
        tgd=v[:, 25], health=np.nan_to_num(v[:, 24], nan=1.0), sv_accuracy=v[:, 23],
        alpha=np.asarray(alpha, float), beta=np.asarray(beta, float), sat=sat, system=system,
        tgd2=np.where(system == "G", np.nan, v[:, 26]), data_source=src, bds_alpha=bds_first[:4].copy(),
        bds_beta=bds_first[4:].copy(), bds_iono_hourly=bds_hourly, gal_ai=gal_ai, version=version)


def _days_since_gps_epoch(year, month, day) -> np.ndarray:
    """Whole days from 1980-01-06 to the calendar dates (integer arrays)."""
    d = (np.asarray(year) - 1970).astype("datetime64[Y]").astype("datetime64[M]") \
        + (np.asarray(month) - 1).astype("timedelta64[M]")
    d = d.astype("datetime64[D]") + (np.asarray(day) - 1).astype("timedelta64[D]")
    return (d - np.datetime64("1980-01-06", "D")).astype(int)


def _numbers(path, fields: bytes) -> np.ndarray:
    """Fixed-width RINEX numbers (19 characters each, ``D`` or ``E`` exponents, blank: NaN) as floats."""
    u = np.frombuffer(bytearray(fields.replace(b"D", b"E").replace(b"d", b"e")), dtype=np.uint8).reshape(-1, 19)
    u[(u <= 32).all(axis=1), :3] = np.frombuffer(b"nan", np.uint8)        # blank: not given
    try:
        return u.view("S19").ravel().astype(float)     # (the conversion skips the blanks around a number)
    except ValueError as e:
        raise ValueError(f"{path}: a navigation record holds a field that is not a number ({e})") from None


def _toc_toe(system, days, secs, toe_sow, week_field, week0):
    """toc and toe in GPS seconds of GPS week ``week0`` (BeiDou's converted from BDT)."""
    bds = system == "C"
    with np.errstate(invalid="ignore"):
        week_sys = week_field.astype(int)
    week_gps = np.where(bds, week_sys + BDT_WEEK_OFFSET, week_sys)
    toc = (days - 7 * week0) * 86400.0 + secs - np.where(bds, BDT_MINUS_GPST, 0.0)
    toe = toe_sow + (week_gps - week0) * SECONDS_PER_WEEK - np.where(bds, BDT_MINUS_GPST, 0.0)
    toe = np.where(toe - toc > SECONDS_PER_WEEK / 2, toe - SECONDS_PER_WEEK, toe)
    toe = np.where(toc - toe > SECONDS_PER_WEEK / 2, toe + SECONDS_PER_WEEK, toe)
    return toc, toe


def _fast_fields(table: np.ndarray, starts: np.ndarray) -> bytes:
    """The 31 value fields (589 characters) of the records starting at lines ``starts`` of ``table``."""
    rows = np.concatenate([table[starts, 23:80],
                           table[starts[:, None] + np.arange(1, 8)[None, :], 4:80].reshape(len(starts), -1)], axis=1)
    return np.ascontiguousarray(rows).tobytes()


def _fast_records3(raw: bytes, start: int):
    """GPS/BeiDou/Galileo records of a RINEX 3 navigation body whose lines are all 80 characters, at once.

    Returns (sats, calendar epochs (K, 6), the body as a (lines, 81) byte table, the first line
    of each record) or None when the lines are not uniform (then the record-by-record path reads
    the file). :func:`_fast_fields` takes the value fields of chosen records from the table.
    """
    size = len(raw) - start
    if raw.endswith(b"\n"):
        a = np.frombuffer(raw, dtype=np.uint8, offset=start)          # (no copy of the body)
    else:
        a = np.frombuffer(raw[start:] + b"\n", dtype=np.uint8)
        size += 1
    n = size // 81
    if n == 0 or size % 81 or b"\r" in raw[start:start + 200]:
        return None
    a = a.reshape(n, 81)
    if not (a[:, 80] == 10).all():
        return None
    first = a[:, 0]
    starts = np.flatnonzero((first == ord("G")) | (first == ord("C")) | (first == ord("E")))
    if starts.size == 0:
        return None
    starts = starts[starts + 7 < n]
    cont = a[starts[:, None] + np.arange(1, 8)[None, :], :4]          # the 7 lines after each start
    ok = (cont == 32).all(axis=(1, 2))
    starts = starts[ok]
    head = a[starts]
    sats = head[:, :3].copy()
    sats[sats == 32] = 48                                            # "G 5" -> "G05"
    sats = sats.view("S3").ravel().astype("<U3")
    d = head[:, 4:23].astype(np.int64) - 48          # 'YYYY MM DD hh mm ss' as digits
    if ((d[:, _EPOCH_DIGITS] >= 0) & (d[:, _EPOCH_DIGITS] <= 9)).all():
        cal = np.stack([d[:, 0] * 1000 + d[:, 1] * 100 + d[:, 2] * 10 + d[:, 3]]
                       + [d[:, k] * 10 + d[:, k + 1] for k in (5, 8, 11, 14, 17)], axis=1)
    else:                                             # blank-padded numbers: convert the text
        cal = np.stack([head[:, k:k + w].copy().view(f"S{w}").ravel().astype(int)
                        for k, w in ((4, 4), (9, 2), (12, 2), (15, 2), (18, 2), (21, 2))], axis=1)
    return sats, cal, a, starts


_EPOCH_DIGITS = [0, 1, 2, 3, 5, 6, 8, 9, 11, 12, 14, 15, 17, 18]


def _nav_record(block: list):
    """One Keplerian record (8 lines): satellite, calendar epoch, its 31 value fields as one fixed-width string."""
    if len(block) < 8:
        return None
    head = block[0]
    sat = head[:3].replace(" ", "0")
    try:
        cal = (int(head[4:8]), int(head[9:11]), int(head[12:14]), int(head[15:17]), int(head[18:20]),
               int(head[21:23]))
    except ValueError:
        return None
    fields = head[23:80].ljust(57) + "".join(ln[4:80].ljust(76) for ln in block[1:8])
    return sat, cal, fields


# ---- precise orbits (SP3) -------------------------------------------------------------------

@dataclass
class PreciseOrbits:
    """Precise satellite positions and clocks of an SP3 file (IGS final orbits and the like).

    ``sats`` (S,) identifiers; ``week`` and ``tow`` (M,) GPS time of the epochs; ``positions``
    (M, S, 3) ECEF (m, the satellites' centres of mass in the IGS frame); ``clocks`` (M, S)
    satellite clock offsets (s), NaN where the file has none (999999.999999) or no position.
    """

    path: Path
    sats: np.ndarray
    week: int
    tow: np.ndarray
    positions: np.ndarray
    clocks: np.ndarray
    time_system: str = "GPS"


def read_sp3(path) -> PreciseOrbits:
    """Read an SP3-c or SP3-d file (positions in km and clocks in µs in the file; metres and seconds here).

    Examples
    --------
    >>> from mcsensors import datasets
    >>> sp3 = read_sp3(datasets.load_tlse_2022().sp3)
    >>> sp3.positions.shape, sp3.tow[:2].tolist(), str(sp3.sats[0])
    ((96, 32, 3), [518400.0, 519300.0], 'G01')
    """
    path = Path(path)
    lines = read_text(path).splitlines()
    if not lines or not lines[0].startswith("#") or lines[0][1:2] not in "abcd":
        raise ValueError(f"{path} is not an SP3 file (its first line must start with '#a'…'#d')")
    time_system = "GPS"
    for ln in lines[:40]:
        if ln.startswith("%c") and ln[9:12].strip():
            time_system = ln[9:12].strip()
            break
    if time_system not in ("GPS", "ccc"):
        raise ValueError(f"{path}: time system {time_system!r}; only GPS time is supported")
    epochs, rows = [], []
    for ln in lines:
        if ln.startswith("*"):
            yy, mo, dd, hh, mi = (int(ln[k:k + w]) for k, w in ((3, 4), (8, 2), (11, 2), (14, 2), (17, 2)))
            epochs.append(gps_week_tow(yy, mo, dd, hh, mi, _seconds_ns(ln[20:31])))
            rows.append({})
        elif ln.startswith("P") and rows:
            sat = ln[1:4].replace(" ", "0")
            vals = [float(ln[4 + 14 * k:18 + 14 * k]) for k in range(4)]
            rows[-1][sat] = vals
    if not epochs:
        raise ValueError(f"{path} holds no epochs ('*' lines)")
    sats = np.array(sorted({s for r in rows for s in r}), dtype="<U3")
    week0 = epochs[0][0]
    tow = np.array([t + (w - week0) * SECONDS_PER_WEEK for w, t in epochs])
    col = {s: j for j, s in enumerate(sats)}
    cube = np.full((len(rows), len(sats), 4), np.nan)
    for m, r in enumerate(rows):
        for s_, v in r.items():
            cube[m, col[s_]] = v
    pos = cube[..., :3] * 1e3
    bad_pos = (np.abs(cube[..., :3]) < 1e-9).all(axis=-1)
    pos[bad_pos] = np.nan
    clk = np.where(np.abs(cube[..., 3]) >= 999999.0, np.nan, cube[..., 3] * 1e-6)
    clk[bad_pos] = np.nan
    return PreciseOrbits(path=path, sats=sats, week=int(week0), tow=tow, positions=pos, clocks=clk,
                         time_system="GPS")

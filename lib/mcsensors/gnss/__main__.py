"""``python -m mcsensors.gnss spp OBS NAV …``: single-point positioning as a program
(the counterpart of RTKLIB's ``rnx2rtkp``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .spp import PositionSolutions, single_point_positions


# ---- command line ----------------------------------------------------------------------------------------

def _format_positions(sol: PositionSolutions, header: str) -> str:
    """Fixes as text, one line per epoch with a fix, in the layout of RTKLIB's ``xyz`` output (GPST)."""
    t = np.datetime64("1980-01-06T00:00:00", "ns") + np.timedelta64(int(sol.week) * 7, "D") \
        + np.round(sol.times * 1e9).astype("int64").astype("timedelta64[ns]")
    stamps = np.datetime_as_string(t, unit="ms")
    ok = np.isfinite(sol.positions[:, 0])
    lines = [f"% {header}",
             f"% {'GPST':<23s} {'x-ecef(m)':>14s} {'y-ecef(m)':>14s} {'z-ecef(m)':>14s} {'ns':>3s} {'pdop':>6s}"]
    for m in np.flatnonzero(ok):
        x, y, z = sol.positions[m]
        lines.append(f"{stamps[m].replace('-', '/').replace('T', ' ')} {x:14.4f} {y:14.4f} {z:14.4f} "
                     f"{int(sol.n_sats[m]):3d} {sol.dop.pdop[m]:6.2f}")
    return "\n".join(lines) + "\n"


_USAGE = """usage: python -m mcsensors.gnss spp OBS NAV [--systems G] [--weights elevation|ura|none] [--mask 15]
                                  [--no-iono] [--no-tropo] [--raim] [-o FILE]

Single-point positioning of RINEX files (mcsensors.gnss.single_point_positions): one line per epoch
with a fix (GPST, ECEF x y z in m, satellites used, PDOP), on standard output or in FILE.

  OBS               RINEX observation file (2.1x, 3.0x, 4.0x; plain, gzip, zip, Hatanaka)
  NAV               RINEX navigation file of the same day
  --systems G       systems to use: G, C, E, GC, GEC, ... (default G)
  --weights W       elevation (default), ura (also the broadcast accuracy, as RTKLIB), none
  --mask DEG        elevation mask in degrees (default 15)
  --no-iono         no broadcast ionosphere correction
  --no-tropo        no Saastamoinen troposphere correction
  --raim            exclude one faulty satellite per epoch (chi-square test)
  -o, --output FILE write the fixes to FILE
"""


def _spp_arguments(argv: list) -> dict:
    """The options of ``spp`` (a small parser: argparse alone takes longer to import and set up than a fix)."""
    opts = dict(systems="G", weights="elevation", mask=15.0, iono=True, tropo=True, raim=False, output=None)
    files = []
    flags = {"--no-iono": ("iono", False), "--no-tropo": ("tropo", False), "--raim": ("raim", True)}
    valued = {"--systems": "systems", "--weights": "weights", "--mask": "mask", "-o": "output", "--output": "output"}
    k = 0
    while k < len(argv):
        a = argv[k]
        name, eq, value = a.partition("=") if a.startswith("--") else (a, "", "")
        if name in flags and not eq:
            opts[flags[name][0]] = flags[name][1]
        elif name in valued:
            if not eq:
                if k + 1 >= len(argv):
                    raise ValueError(f"{name} needs a value")
                k += 1
                value = argv[k]
            opts[valued[name]] = value
        elif a.startswith("-") and a != "-":
            raise ValueError(f"unknown option {a}")
        else:
            files.append(a)
        k += 1
    if len(files) != 2:
        raise ValueError(f"spp takes an observation file and a navigation file, got {len(files)} file names")
    if opts["weights"] not in ("elevation", "ura", "none"):
        raise ValueError(f"--weights must be elevation, ura or none, got {opts['weights']!r}")
    try:
        opts["mask"] = float(opts["mask"])
    except ValueError:
        raise ValueError(f"--mask must be a number of degrees, got {opts['mask']!r}") from None
    opts["obs"], opts["nav"] = files
    return opts


def _main(argv=None) -> int:
    """``python -m mcsensors.gnss spp OBS NAV [--systems GEC] …``: the fixes of a RINEX file, as a program.

    The whole-process counterpart of RTKLIB's ``rnx2rtkp`` (``benchmarks/bench_gnss.py`` times
    the two on the same files): reads the files, runs :func:`single_point_positions` and
    writes one line per epoch (standard output, or ``-o FILE``). Returns the exit status:
    0, or 2 with the message on standard error when the arguments or the input are refused.
    """
    import sys

    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help") or "-h" in argv[1:] or "--help" in argv[1:]:
        sys.stdout.write(_USAGE)
        return 0 if argv else 2
    try:
        if argv[0] != "spp":
            raise ValueError(f"unknown command {argv[0]!r}: the command is spp")
        a = _spp_arguments(argv[1:])
        weights = None if a["weights"] == "none" else a["weights"]
        sol = single_point_positions(a["obs"], a["nav"], systems=a["systems"], weights=weights,
                                     elevation_mask_deg=a["mask"], iono=a["iono"], tropo=a["tropo"], raim=a["raim"])
    except (ValueError, FileNotFoundError) as e:
        sys.stderr.write(f"python -m mcsensors.gnss spp: {e}\n(python -m mcsensors.gnss --help for the options)\n")
        return 2
    header = (f"mcsensors.gnss spp {Path(a['obs']).name} {Path(a['nav']).name}: station {sol.station}, "
              f"systems {sol.system_order}, weights {a['weights']}, mask {a['mask']:g} deg, "
              f"iono {a['iono']}, tropo {a['tropo']}, raim {a['raim']}")
    text = _format_positions(sol, header)
    if a["output"]:
        Path(a["output"]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())

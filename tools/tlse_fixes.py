"""Store the library's own multi-GNSS fixes of the TLSE hour with the data set.

Run from the repository root after a change to the positioning: ``python tools/tlse_fixes.py``, then refresh
``data/SHA256SUMS`` (see ``data/README.md``). ``tests/lib/test_gnss.py`` fails while the stored fixes
differ from what ``gnss.single_point_positions`` computes now.

Why they are stored: assignment 07's task 7 analyses them, and the solver must be absent from the kernel
that grades it (task 5 asks students to write that solver), so the task reads the fixes instead of computing them.
"""

from __future__ import annotations

from mcsensors import datasets, gnss

SYSTEMS = ("G", "C", "GC", "GE", "GEC")


def compute(tl=None) -> dict:
    """``{systems: PositionSolutions}`` with the default options, as stored."""
    tl = tl or datasets.load_tlse_2022()
    obs, nav = gnss.read_rinex_obs(tl.obs), gnss.read_rinex_nav(tl.nav)
    return {s: gnss.single_point_positions(obs, nav, systems=s) for s in SYSTEMS}


def main() -> None:
    tl = datasets.load_tlse_2022()
    out = tl.source / datasets.TLSE_FIXES_DIR
    out.mkdir(exist_ok=True)
    for s, sol in compute(tl).items():
        print("wrote", sol.save(out / f"spp_{s}.npz"))


if __name__ == "__main__":
    main()

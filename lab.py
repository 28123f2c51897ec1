"""Set up the course and open JupyterLab: `python lab.py` (Windows: `py lab.py`), the same as `make lab`.

Runs with any Python >= 3.11 from a fresh clone (nothing installed yet); see lib/mcsensors/lab.py,
or `python lab.py --help`.
"""
import sys
from pathlib import Path

# The library is not installed before the first set-up: import it from the clone.
sys.path.insert(0, str(Path(__file__).resolve().parent / "lib"))

from mcsensors.lab import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

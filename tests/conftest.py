"""Settings for the whole test suite."""

import os

# Grading needs the course secret (mcsensors_instructor.verdicts); the tests use one of their own,
# never a real term's, and tests that need another or none set it themselves.
os.environ.setdefault("MCSENSORS_SECRET", "mcsensors-test-suite-secret-0001")

"""Settings every test starts from.

Capacity calibration (timing every study's robots in a separate process after start-up) is
off unless a test turns it on: the suite starts servers and apps hundreds of times, and each
measurement would compete with the test for the machine's two cores.
"""

from __future__ import annotations

import os

os.environ.setdefault("STUDY_CAPACITY_CALIBRATION", "off")

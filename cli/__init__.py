"""The click front end of hybridstab: parses flags, calls the library, prints. No numerics here."""

import time

#: the earliest moment the CLI sees (the phase timings of ``run --json`` start here)
STARTED = time.perf_counter()

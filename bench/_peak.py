"""Run a kinverify command and append its peak memory (VmHWM, kB) to the file named by the
environment variable KINVERIFY_PEAK_FILE: the high-water mark of this process's own memory,
which, unlike wait4's ru_maxrss, does not count the pages of the process that forked it."""

from __future__ import annotations

import os
import sys

from kinverify.cli import main

if __name__ == "__main__":
    try:
        code = main(sys.argv[1:])
    finally:
        with open("/proc/self/status") as status:
            peak = next(line.split()[1] for line in status if line.startswith("VmHWM:"))
        with open(os.environ["KINVERIFY_PEAK_FILE"], "a") as out:
            out.write(f"{peak}\n")
    sys.exit(code)

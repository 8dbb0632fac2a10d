"""How long a full garbage collection stops a warmed-up remote controller, before and after
:func:`links.collector.freeze_after_warmup`.

The process imports what ``interact controller`` imports, builds the arm's impedance law from the
home state and steps it (numba compiles or loads its kernels), then times ``gc.collect()`` (a full
collection: what the interpreter runs by itself now and then) ``--repeats`` times, freezes, and times
it again; medians and maxima in ms, and the objects a collection walks.

    python benchmarks/collector_pause.py
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path


def _collections(repeats: int) -> list[float]:
    seconds = []
    for _ in range(repeats):
        started = time.perf_counter()
        gc.collect()
        seconds.append(time.perf_counter() - started)
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    import numpy as np

    import sims.cli  # noqa: F401  (what interact controller loads)
    from platforms.arm.model import HOME, ArmState
    from sims.servers import remote_laws

    zero = np.zeros(6)
    law = remote_laws.impedance(ArmState(HOME, zero, zero, applied_torque=zero), 0.002, 0.002)
    for _ in range(100):
        law.step(ArmState(HOME, zero, zero, applied_torque=zero))
    for label, freeze in (("before freezing", False), ("after freeze_after_warmup", True)):
        if freeze:
            from links.collector import freeze_after_warmup

            freeze_after_warmup()
        walked = len(gc.get_objects())
        seconds = np.array(_collections(args.repeats)) * 1e3
        print(f"{label:<26} full collection median {np.median(seconds):6.2f} ms  max {seconds.max():6.2f} ms  ({walked} objects walked)")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    main()

#!/usr/bin/env python3
"""Time scipy's ConvexHull epsilon on exactly the wrench sets `grasplab bench quality` timed.

    python3 benches/scipy_quality.py DIR/sets.json [DIR/scipy.json]

`grasplab bench quality --out DIR` writes DIR/sets.json (the seeded wrench sets of each contact
count, and a fingerprint of them); this script computes each set's Ferrari-Canny epsilon the way
a Python user would (scipy.spatial.ConvexHull, the least facet offset when the origin is inside),
times it as the bench times its own (whole passes over the grasps, at least the same repeats
and at least a second), and writes the medians, its epsilons and the fingerprint to
DIR/scipy.json. `grasplab bench quality --out DIR` prints the ratios when that file is there and
its fingerprint matches; `--scipy` runs this script itself in the same sitting. Needs numpy and
scipy (`pip install numpy scipy`).
"""

import json
import statistics
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial import QhullError

# As the bench's own MIN_SECONDS: time spent on each size at the least.
MIN_SECONDS = 1.0


def epsilon(points):
    """Least distance from the origin to a facet of the hull, 0 without force closure."""
    try:
        hull = ConvexHull(points)
    except QhullError:
        return 0.0
    offsets = -hull.equations[:, -1]
    least = float(offsets.min())
    return least if least > 0.0 else 0.0


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    source = sys.argv[1]
    target = sys.argv[2] if len(sys.argv) == 3 else source.rsplit("/", 1)[0] + "/scipy.json"
    with open(source) as f:
        sets = json.load(f)
    out = {"fingerprint": sets["fingerprint"], "scipy": __import__("scipy").__version__, "sizes": []}
    for size in sets["sizes"]:
        times = []
        epsilons = []
        grasps = [np.asarray(g, dtype=float) for g in size["grasps"]]
        # Whole passes over the grasps, at least `repeats` and at least MIN_SECONDS, as the
        # bench times its own: noise then spoils some timings of every grasp.
        started = time.perf_counter()
        passes = 0
        while passes < max(size["repeats"], 1) or time.perf_counter() - started < MIN_SECONDS:
            for points in grasps:
                t0 = time.perf_counter()
                e = epsilon(points)
                times.append((time.perf_counter() - t0) * 1e3)
                if passes == 0:
                    epsilons.append(e)
            passes += 1
            if not grasps:
                break
        ms = statistics.median(times)
        out["sizes"].append({"contacts": size["contacts"], "median_ms": ms, "epsilons": epsilons})
        print(f"{size['contacts']:>4} contacts: scipy {ms:.3f} ms per grasp (median of {len(times)})", flush=True)
    with open(target, "w") as f:
        json.dump(out, f)
    print(f"wrote {target}")


if __name__ == "__main__":
    main()

"""The main job from Python: ``grasplab.bench(...)``, what ``grasplab bench --json`` prints."""

from __future__ import annotations

import json
from typing import Any

from . import _native


def bench(**options: Any) -> dict[str, Any]:
    """Run the main job (``grasplab bench``) and return its report as a dict.

    The same engine, defaults and numbers as the command line: grasping episodes on the
    benchmark objects, methods side by side, under the pose-uncertainty protocol. Keyword
    arguments are the command's options with underscores, for example::

        report = grasplab.bench(objects=["bottle-0.9"], methods=["none"], episodes=4,
                                plan_samples=300, seed=1, quiet=True)
        report["methods"][0]["success"]   # share held after 0..N adjustments

    ``objects``, ``methods`` (lists of names), ``episodes``, ``adjustments`` (5), ``seed`` (1),
    ``threads`` (0: all cores), ``scale`` ("quick" or "paper"), ``protocol``
    ("pose-uncertainty" or "random-pregrasp"), ``sigma_xy`` (m), ``sigma_yaw`` (degrees),
    ``planned_grasps``, ``plan_samples``, ``db`` and ``stability`` (paths; default: the cached
    defaults, built on first use into ``$GRASPLAB_CACHE`` or the user's cache folder),
    ``classifier``, ``hand_friction``, ``back_off`` (m), ``adjust_unfelt``, ``link_contacts``,
    ``no_confusion``, ``shard`` ("I/N"), ``out`` (a folder for the CSV, JSON and PNG files) and
    ``quiet`` (no progress bars or cache lines on stderr).

    The keys are those of ``grasplab bench --json``: ``protocol``, ``methods``, ``paired``,
    ``time_split``, ``objects``, ``targets``, ``settings``, ``database``, ``model``, ``shard``
    and ``episodes``. A misspelt option raises TypeError; a bad value, ``GraspLabError``.
    """
    return json.loads(_native.bench(**options))

"""The ``auto`` pipeline: screen -> robust start -> refine -> uncertainty -> diagnostics.

:func:`run_auto` runs the stages of :mod:`.auto` in sequence on the :class:`Stations`;
the stages' own work is in :mod:`.screening`, :mod:`.robust_start`, :mod:`.outliers`
and the pose model (:mod:`dualquat.handeye.model`).
"""

from .auto import MIN_POSES_FOR_SAMPLING, AutoOptions, AutoOutcome, Stations, run_auto

__all__ = ["MIN_POSES_FOR_SAMPLING", "AutoOptions", "AutoOutcome", "Stations", "run_auto"]

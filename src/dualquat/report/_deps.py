"""The optional dependency of the report: matplotlib, imported only when a report is made."""

from __future__ import annotations

from types import ModuleType

__all__ = ["INSTALL_HINT", "import_matplotlib"]

#: How to get the report's dependencies; every "matplotlib is missing" error says it.
INSTALL_HINT = 'pip install "dualquat[report]"'


def import_matplotlib() -> ModuleType:
    """Import and return :mod:`matplotlib`, or raise an ImportError that says how to install it.

    Nothing here selects a backend or touches :mod:`matplotlib.pyplot`: the report
    draws on :class:`matplotlib.figure.Figure` objects with the Agg canvas, so a
    caller's interactive backend and open figures are left alone.

    Raises
    ------
    ImportError
        If matplotlib (with its Agg backend and mplot3d) cannot be imported.
    """
    try:
        import matplotlib
        import matplotlib.backends.backend_agg  # the canvas of every report figure
        import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)
    except ImportError as exc:
        raise ImportError(
            f"The calibration report draws its charts with matplotlib, which is not installed: {INSTALL_HINT}"
        ) from exc
    return matplotlib

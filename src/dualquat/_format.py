"""Number formatting that reproduces what the seed's MATLAB toolbox prints.

``dqdisp`` formats every component as MATLAB's ``num2str`` does for a scalar:
at least five significant digits, and enough to show four decimals of any value
of ten or more (``0.98335``, ``-12.6473``, ``138.774``, ``-207.3512``); integers
print as integers.  The worked numbers of the seed document come out verbatim.
"""

from __future__ import annotations

import math

__all__ = ["format_dual_number", "format_dual_quaternion", "format_quaternion", "num2str"]


def num2str(x: float) -> str:
    """Format one real number as MATLAB's ``num2str(x)`` does.

    Examples
    --------
    >>> num2str(0.98334744), num2str(-12.64729), num2str(138.77403), num2str(-40.0)
    ('0.98335', '-12.6473', '138.774', '-40')
    """
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Inf" if x > 0 else "-Inf"
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    digits = max(math.floor(math.log10(abs(x))) + 5, 5)
    return f"{x:.{min(digits, 16)}g}"


def format_quaternion(q: tuple[float, float, float, float] | list[float]) -> str:
    """``(w + xi + yj + zk)`` with each component as :func:`num2str` prints it."""
    w, x, y, z = (num2str(c) for c in q)
    return f"({w} + {x}i + {y}j + {z}k)"


def format_dual_quaternion(dq: list[float]) -> str:
    """``(real) + ε(dual)``, the seed's ``dqdisp`` line."""
    return f"{format_quaternion(dq[:4])} + ε{format_quaternion(dq[4:])}"


def format_dual_number(x: list[float]) -> str:
    """``a + bε`` for a dual number (``a - bε`` when b is negative)."""
    a, b = float(x[0]), float(x[1])
    sign = "-" if b < 0 or (b == 0 and math.copysign(1.0, b) < 0) else "+"
    return f"{num2str(a)} {sign} {num2str(abs(b))}ε"

"""How numbers and counts read in tables and messages for people (JSON keeps the raw values)."""

from __future__ import annotations

__all__ = ["NOISE_FLOOR", "quantity", "plural"]

#: Magnitudes below this print as 0: numerical noise, not a quantity [m, rad, N·m or N].
NOISE_FLOOR = 1e-12


def quantity(value: float, unit: str = "", digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, ``"0"`` below :data:`NOISE_FLOOR`, then ``unit``."""
    text = "0" if abs(value) < NOISE_FLOOR else f"{value:.{digits}g}"
    return f"{text} {unit}" if unit else text


def plural(count: int, noun: str, plural_form: str | None = None) -> str:
    """``"1 external variable"``, ``"2 external variables"``."""
    return f"{count} {noun if count == 1 else (plural_form or noun + 's')}"

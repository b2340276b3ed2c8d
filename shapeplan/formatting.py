"""How numbers and counts read in tables and messages for people (JSON keeps the raw values)."""

from __future__ import annotations

__all__ = ["NOISE_FLOOR", "quantity", "quantities", "plural", "listing", "LISTING_MOST"]

#: Names a message lists before it says how many more there are.
LISTING_MOST = 8

#: Magnitudes below this print as 0: numerical noise, not a quantity [m, rad, N·m or N].
NOISE_FLOOR = 1e-12


def quantity(value: float, unit: str = "", digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, ``"0"`` below :data:`NOISE_FLOOR`, then ``unit``."""
    text = "0" if abs(value) < NOISE_FLOOR else f"{value:.{digits}g}"
    return f"{text} {unit}" if unit else text


def quantities(values, unit: str = "", digits: int = 3) -> list[str]:
    """Several related values (an RMS beside its max): the noise floor applies only when all are below it.

    A floor applied to one of them alone reads as a contradiction ("RMSE 0 m, max 2.4e-12 m").
    """
    values = [float(v) for v in values]
    if all(abs(v) < NOISE_FLOOR for v in values):
        return [quantity(v, unit, digits) for v in values]
    return [f"{v:.{digits}g} {unit}" if unit else f"{v:.{digits}g}" for v in values]


def plural(count: int, noun: str, plural_form: str | None = None) -> str:
    """``"1 external variable"``, ``"2 external variables"``."""
    return f"{count} {noun if count == 1 else (plural_form or noun + 's')}"


def listing(names, most: int = LISTING_MOST) -> str:
    """``"a, b, c"``, or the first ``most`` and ``"and 41 more"``: a message lists what a reader can read."""
    names = list(names)
    if len(names) <= most:
        return ", ".join(names)
    return ", ".join(names[:most]) + f" and {len(names) - most} more"

"""The planners, by name: a planner is one registration, read by the planner, the checker and the CLI.

A :class:`Planner` says what it is called, which properties (:mod:`shapeplan.properties`) it
needs, which options it takes, and where its solver is; :func:`shapeplan.plan` validates, calls
the solver and judges what it returns (a :class:`~shapeplan.planning.planner.PlannerResult`) the same way
for every planner. The checker reports each property's ``needed_by`` from here, and the CLI's
``--method`` offers every registered name. Adding a planner is one :func:`register_planner` call
in the module that defines its solver, nothing else::

    register_planner(Planner("mine", needs=("kinetic_symmetry", "i"), solve=my_solver,
                             summary="what it does, in a line"))

This module sits below the checker and the planners and imports neither: a built-in solver is
named by its ``"module:function"`` path and imported when a plan first asks for it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .errors import InputError

__all__ = ["Planner", "PLANNERS", "register_planner", "unregister_planner", "get_planner", "planner_names",
           "needed_by", "solver_of", "BASE_PROPERTIES"]

#: What both built-in planners need: kinetic symmetry and properties (i)–(viii) of METHOD.md §2.
BASE_PROPERTIES = ("kinetic_symmetry", "i", "ii", "iii", "iv", "v", "vi", "vii", "viii")


@dataclass(frozen=True)
class Planner:
    """One planning method.

    Attributes:
        name: What ``method=`` and ``--method`` call it.
        needs: Ids of the properties it needs; :func:`shapeplan.plan` refuses a System that lacks one.
        solve: ``solve(system, trajectory, lin, dt, **options) -> PlannerResult`` (``lin`` the output
            linearisation, ``dt`` the output sample period [s]), or its ``"module:function"`` path.
        options: Option name -> ``(default, choices)``; ``choices`` None for any value. Only these
            options reach the solver.
        summary: One line for ``--help`` and the docs.
    """

    name: str
    needs: tuple[str, ...]
    solve: Callable | str
    options: Mapping[str, tuple] = field(default_factory=dict)
    summary: str = ""


#: Every registered planner, by name, in registration order.
PLANNERS: dict[str, Planner] = {}


def register_planner(planner: Planner) -> Planner:
    """Add ``planner`` (a name not taken yet); returns it."""
    if not isinstance(planner, Planner):
        raise TypeError(f"register_planner() takes a Planner, got {type(planner).__name__}")
    if planner.name in PLANNERS:
        raise ValueError(f"a planner named {planner.name!r} is registered already")
    PLANNERS[planner.name] = planner
    return planner


def unregister_planner(name: str) -> None:
    """Remove the planner ``name`` (tests register trivial ones)."""
    PLANNERS.pop(name, None)


def planner_names() -> tuple[str, ...]:
    """The registered planners' names, in registration order."""
    return tuple(PLANNERS)


def get_planner(method) -> Planner:
    """The planner called ``method``; InputError naming the registered ones otherwise."""
    if isinstance(method, str) and method in PLANNERS:
        return PLANNERS[method]
    raise InputError(f"method must be one of {', '.join(map(repr, PLANNERS))}, got {method!r}", option="method")


def needed_by(property_id: str) -> tuple[str, ...]:
    """The planners that need property ``property_id``."""
    return tuple(name for name, p in PLANNERS.items() if property_id in p.needs)


def solver_of(planner: Planner) -> Callable:
    """The planner's solver, imported from its ``"module:function"`` path on first use."""
    if callable(planner.solve):
        return planner.solve
    module, _, function = planner.solve.partition(":")
    return getattr(importlib.import_module(module), function)


register_planner(Planner(
    "exact", BASE_PROPERTIES + ("hyperbolic", "plane_symmetry", "pitch_hyperbolic"),
    "shapeplan.planning.planner:solve_exact",
    summary="stable inversion of the output-form constraint: exact tracking, pre- and post-actuation"))
register_planner(Planner(
    "paper", BASE_PROPERTIES, "shapeplan.planning.planner:solve_paper", options={"maps": ("tied", ("tied", "free"))},
    summary="the seed paper's constant maps q_s = K ÿ_d (METHOD.md §4); maps 'tied' (physical) or 'free' (as written)"))

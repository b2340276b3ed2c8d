"""``check``: kinetic symmetry, properties (i)–(xi) of METHOD.md §2 and the exact planner's need, each with evidence.

The checker is a registry (:data:`~shapeplan.properties.registry.REGISTRY`): one function per
property (:mod:`shapeplan.properties.definitions`), registered with
:func:`~shapeplan.properties.registry.register` under its id with its title, the planners that
need it and the verdicts it builds on, evaluated in order on one
:class:`~shapeplan.properties.registry.Neighbourhood` (all of them by :func:`check`, those a
planner needs by :func:`property_verdicts`), and reported as a
:class:`~shapeplan.properties.report.PropertyReport`.
"""

from __future__ import annotations

import weakref

from ..model.system import System
from ..planners import get_planner
from .definitions import PROPERTY_IDS
from .registry import REGISTRY, Neighbourhood, PropertyResult
from .report import PropertyReport

__all__ = ["applicable_properties", "check", "property_report", "property_verdicts", "required_properties"]


def applicable_properties(system: System) -> tuple[str, ...]:
    """The ids of the properties that apply to ``system``, in registry order (a two-wheeler that steers has
    three more: :mod:`shapeplan.properties.plane`)."""
    return tuple(pid for pid, prop in REGISTRY.items() if prop.applies_to(system))


def required_properties(method: str) -> tuple[str, ...]:
    """The properties the planner ``method`` needs (:mod:`shapeplan.planners`), in registry order."""
    needs = get_planner(method).needs
    unknown = [pid for pid in needs if pid not in REGISTRY]
    if unknown:
        raise KeyError(f"planner {method!r} needs unknown propert{'y' if len(unknown) == 1 else 'ies'} "
                       f"{', '.join(map(repr, unknown))}; registered: {', '.join(REGISTRY)}")
    return tuple(pid for pid in REGISTRY if pid in needs)


#: :func:`check`'s default neighbourhood: samples, half-width [rad] or [m], seed.
_SAMPLES, _RADIUS, _SEED = 24, 0.1, 0


def check(system: System, *, samples: int = _SAMPLES, radius: float = _RADIUS, seed: int = _SEED) -> PropertyReport:
    """Check kinetic symmetry, properties (i)–(xi) of METHOD.md §2 and what the exact planner needs.

    Every property of :data:`~shapeplan.properties.registry.REGISTRY` is decided in order on one
    :class:`~shapeplan.properties.registry.Neighbourhood`.

    Args:
        system: The system to check.
        samples: Number of neighbourhood samples.
        radius: Half-width of the neighbourhood of the origin for the shape variables, in
            [rad] or [m]; external variables are sampled over ±1.
        seed: Seed of the neighbourhood samples.
    """
    from ..model.system import require_system

    require_system(system, "check")
    return _report(_decide(Neighbourhood(system, samples, radius, seed), PROPERTY_IDS))


def _decide(nb: Neighbourhood, ids) -> Neighbourhood:
    """Decide the properties ``ids`` not decided yet on ``nb``, with those they use, in registry order."""
    wanted = set(ids)
    unknown = sorted(wanted - REGISTRY.keys())
    if unknown:
        raise KeyError(f"no property {', '.join(map(repr, unknown))}; valid: {', '.join(PROPERTY_IDS)}")
    for pid in reversed(PROPERTY_IDS):  # later properties use earlier ones only
        if pid in wanted:
            wanted.update(REGISTRY[pid].uses)
    for pid, prop in REGISTRY.items():
        if pid in wanted and pid not in nb.results and prop.applies_to(nb.system):
            nb.results[pid] = prop.decide(nb)
    return nb


def _report(nb: Neighbourhood) -> PropertyReport:
    system, c = nb.system, nb.system.coordinates
    eq = system.equilibrium
    origin_names = {c.independent[k]: float(eq.r[k]) for k in c.shape} if eq is not None else {}
    verdicts = tuple(nb.results[pid] for pid in PROPERTY_IDS if REGISTRY[pid].applies_to(system))
    from .plane import paper_method_reason

    reason = paper_method_reason(system)
    scope = (f"a two-wheeler that steers: kinetic_symmetry, (i)-(xi) and hyperbolic are of the robot along its "
             f"heading (driving straight: external {', '.join(nb.ext_names)}, shape {', '.join(nb.shape_names)}); "
             "plane_symmetry and pitch_hyperbolic of the constrained system in the plane"
             ) if system.differential is not None else ""
    return PropertyReport(system.name, nb.ext_names, nb.shape_names, verdicts, origin_names,
                          eq is None or bool(eq.found), {"paper": reason} if reason else {}, scope)


#: Reports already computed with the default arguments, per System.
_REPORTS: "weakref.WeakKeyDictionary[System, PropertyReport]" = weakref.WeakKeyDictionary()
#: The neighbourhood of :func:`check`'s default arguments, per System, with the verdicts decided on it so far.
_NEIGHBOURHOODS: "weakref.WeakKeyDictionary[System, Neighbourhood]" = weakref.WeakKeyDictionary()


def _default_neighbourhood(system: System) -> Neighbourhood:
    nb = _NEIGHBOURHOODS.get(system)
    if nb is None:
        nb = _NEIGHBOURHOODS[system] = Neighbourhood(system, _SAMPLES, _RADIUS, _SEED)
    return nb


def property_verdicts(system: System, ids) -> dict[str, PropertyResult]:
    """The verdicts on the properties ``ids`` (e.g. :func:`required_properties`), by id.

    Decided with :func:`check`'s default arguments, with the properties they use, once per
    System and then cached: a planner pays for what it needs, and :func:`property_report`
    later for the rest only. The verdicts are :func:`check`'s.
    """
    nb = _decide(_default_neighbourhood(system), ids)
    return {pid: nb.results[pid] for pid in ids if pid in nb.results}


def property_report(system: System) -> PropertyReport:
    """:func:`check` with its default arguments, computed once per System and then cached."""
    report = _REPORTS.get(system)
    if report is None:
        report = _REPORTS[system] = _report(_decide(_default_neighbourhood(system), PROPERTY_IDS))
    return report

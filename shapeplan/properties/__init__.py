"""The checker's floor: kinetic symmetry and properties (i)–(xi) of METHOD.md §2, each with evidence.

Owns the property registry and the properties (:mod:`.check`). ``shapeplan.check`` is
:func:`.check.check`.

May import: :mod:`shapeplan.model` and the shared modules at the top (:mod:`shapeplan.errors`,
:mod:`shapeplan.formatting`, :mod:`shapeplan.validation`, :mod:`shapeplan.planners`). Nothing
above it (planning, loop, view, cli).
"""

from .check import (
    PLANNER_PROPERTIES,
    PROPERTY_IDS,
    PROPERTY_TITLES,
    REGISTRY,
    PropertyReport,
    PropertyResult,
    check,
    property_report,
    property_verdicts,
    register,
    required_properties,
)

__all__ = ["PLANNER_PROPERTIES", "PROPERTY_IDS", "PROPERTY_TITLES", "REGISTRY", "PropertyReport", "PropertyResult",
           "check", "property_report", "property_verdicts", "register", "required_properties"]

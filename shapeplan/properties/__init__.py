"""The checker's floor: kinetic symmetry and properties (i)–(xi) of METHOD.md §2, each with evidence.

Owns the property registry and each verdict (:mod:`.registry`), the properties
(:mod:`.definitions`), the report of all of them (:mod:`.report`) and the checker (:mod:`.check`). ``shapeplan.check`` is
:func:`.check.check`.

May import: :mod:`shapeplan.model` and the shared modules at the top (:mod:`shapeplan.errors`,
:mod:`shapeplan.formatting`, :mod:`shapeplan.validation`, :mod:`shapeplan.planners`). Nothing
above it (planning, loop, view, cli).
"""

from .check import applicable_properties, check, property_report, property_verdicts, required_properties
from .definitions import PLANNER_PROPERTIES, PROPERTY_IDS, PROPERTY_TITLES
from .registry import REGISTRY, PropertyResult, register
from .report import PropertyReport

__all__ = ["applicable_properties", "PLANNER_PROPERTIES", "PROPERTY_IDS", "PROPERTY_TITLES", "REGISTRY", "PropertyReport", "PropertyResult",
           "check", "property_report", "property_verdicts", "register", "required_properties"]

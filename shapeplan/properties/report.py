"""All the verdicts on one System: a :class:`PropertyReport`, as a table for people and JSON for machines."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..formatting import quantity
from .definitions import PROPERTY_IDS, PROPERTY_TITLES
from .registry import PropertyResult

__all__ = ["PropertyReport"]


@dataclass(frozen=True)
class PropertyReport:
    """All verdicts for one System.

    Attributes:
        robot: Robot name.
        external, shape: Joint names of the external and shape variables.
        properties: One :class:`~shapeplan.properties.registry.PropertyResult` per id of
            :data:`~shapeplan.properties.definitions.PROPERTY_IDS`, in that order.
        origin: The upright equilibrium used as origin, by joint name [rad or m].
        origin_found: False when no upright equilibrium was found (``origin`` is then the zero pose).
        not_applicable: Planners that do not apply to the robot whatever its properties, by name, each
            with the reason (the paper's for a two-wheeler that steers, :mod:`shapeplan.properties.plane`).
        scope: What the properties are of, when not all of one model (a two-wheeler that steers: the
            paper's are the robot's along its heading, the plane's of the constrained system); "" otherwise.
    """

    robot: str
    external: list[str]
    shape: list[str]
    properties: tuple[PropertyResult, ...]
    origin: dict[str, float] = field(default_factory=dict)
    origin_found: bool = True
    not_applicable: dict[str, str] = field(default_factory=dict)
    scope: str = ""

    @property
    def holds(self) -> bool:
        return all(p.holds for p in self.properties)

    def __getitem__(self, property_id: str) -> PropertyResult:
        for p in self.properties:
            if p.id == property_id:
                return p
        raise KeyError(f"no property '{property_id}'; valid: {', '.join(PROPERTY_IDS)}")

    def failing(self) -> list[PropertyResult]:
        return [p for p in self.properties if not p.holds]

    def to_dict(self) -> dict[str, Any]:
        return {"robot": self.robot, "holds": self.holds, "external": self.external, "shape": self.shape,
                "properties": [p.to_dict() for p in self.properties],
                **({"not_applicable": dict(self.not_applicable)} if self.not_applicable else {}),
                **({"scope": self.scope} if self.scope else {})}

    def table(self, width: int = 100) -> str:
        """A readable table for people, wrapped to ``width`` columns (a long headline goes on a line of its own)."""
        import textwrap

        lines = [f"robot {self.robot}: external {', '.join(self.external) or '-'}; shape {', '.join(self.shape) or '-'}"]
        if self.scope:
            lines.extend(textwrap.wrap(self.scope, width, subsequent_indent="  ", break_on_hyphens=False))
        pose = ", ".join(f"{k} = {v:.6g}" for k, v in self.origin.items())
        if self.origin and self.origin_found:
            lines.append(f"origin (upright equilibrium): {pose}")
        elif self.origin:
            lines.append(f"origin: no upright equilibrium found in the joints' ranges (no shape pose where the "
                         f"inputs hold gravity); the properties are evaluated at the zero pose {pose}")
        titles = max(len(PROPERTY_TITLES[i]) for i in PROPERTY_IDS)
        indent = " " * 27
        # one line per property when every one fits; else the evidence first, the title below it
        one_line = all(29 + titles + len(_headline(p)) <= width for p in self.properties)
        for p in self.properties:
            mark = "holds" if p.holds else "FAILS"
            if one_line:
                lines.append(f"  {p.id:>16}  {mark:5}  {p.title:<{titles}}  {_headline(p)}")
            else:
                lines.extend(textwrap.wrap(f"  {p.id:>16}  {mark:5}  {_headline(p)}", width,
                                           subsequent_indent=indent + "  ", drop_whitespace=False))
                lines.extend(textwrap.wrap(p.title, width, initial_indent=indent, subsequent_indent=indent))
            if p.reason:
                lines.extend(textwrap.wrap(p.reason, width, initial_indent=indent + "-> ",
                                           subsequent_indent=indent + "   ", break_on_hyphens=False))
        for planner, reason in self.not_applicable.items():
            lines.extend(textwrap.wrap(f"the {planner} planner does not apply: {reason}", width,
                                       subsequent_indent="  ", break_on_hyphens=False))
        lines.append("all properties hold" if self.holds else f"{len(self.failing())} propert{'y' if len(self.failing()) == 1 else 'ies'} fail")
        return "\n".join(lines)


def _headline(p: PropertyResult) -> str:
    key = p.evidence.get("headline")
    if key is None:
        return ""
    value = p.evidence.get(key)
    note = f" {p.evidence['note']}" if p.evidence.get("note") else ""
    if isinstance(value, float):
        return f"{key} = {quantity(value)} (tol {p.tolerance:.1g}){note}"
    if isinstance(value, list) and all(isinstance(v, float) for v in value):
        return f"{key} = [" + ", ".join(quantity(v, digits=4) for v in value) + f"]{note}"
    return f"{key} = {value}{note}"

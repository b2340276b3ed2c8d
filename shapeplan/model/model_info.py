"""What the loader did to a URDF before planning on it: root, ground contact, locked joints, warnings.

A URDF rooted at ``world`` is used as written. A URDF whose root is a free body stands on the
ground by a contact (a ball or a wheel axle) and is re-rooted there; joints that are not part
of the balancing problem may be locked. :class:`ModelInfo` records each of these decisions so
that reports say them instead of hiding them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["GroundContact", "ModelInfo"]


@dataclass(frozen=True)
class GroundContact:
    """The body that touches the ground.

    Attributes:
        link: Link of the ball or wheel(s) (for coaxial wheels, the first of them).
        kind: ``"ball"`` (spatial, two external coordinates) or ``"wheel"`` (planar, one).
        radius_m: Rolling radius [m].
        source: Where the contact came from, e.g. ``"collision sphere of link 'ball'"`` or
            ``"sidecar [ground]"``.
        links: Every link in contact (two for coaxial wheels).
        drive: For wheels, ``"differential"`` (two motors steer: the robot moves in the plane) or
            ``"planar"`` (along its heading only); None for a ball.
        track_m: Distance between the wheel centres of a differential drive [m], else None.
    """

    link: str
    kind: str
    radius_m: float
    source: str
    links: tuple[str, ...] = ()
    drive: str | None = None
    track_m: float | None = None

    def to_dict(self) -> dict:
        return {"link": self.link, "kind": self.kind, "radius_m": self.radius_m, "source": self.source,
                "links": list(self.links or (self.link,)), "drive": self.drive, "track_m": self.track_m}


@dataclass(frozen=True)
class ModelInfo:
    """How the loaded model relates to the URDF.

    Attributes:
        root: ``"world"`` (the URDF's root is fixed to the world, as written) or ``"floating"``
            (the root is a free body, re-rooted at its ground contact).
        ground: The ground contact, or ``None`` for a world-rooted URDF.
        locked: Locked joints and the value each is held at [rad or m].
        warnings: One line for each assumption made about the file.
        ground_joints: Movable joints the ground model adds to a free-root file (ground
            translation, lean, ball rotation); empty for a world-rooted file.
        input_sources: Where each input came from, in the System's input order (e.g.
            ``"a <transmission>"``, ``"<limit effort=\"20\">"``, ``"the actuated list"``).
    """

    root: str = "world"
    ground: GroundContact | None = None
    locked: dict[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    ground_joints: tuple[str, ...] = ()
    input_sources: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """The ``"model"`` object of ``shapeplan check --json``."""
        return {
            "root": self.root,
            "ground": None if self.ground is None else self.ground.to_dict(),
            "locked": dict(self.locked),
            "warnings": list(self.warnings),
        }

    def lines(self, width: int | None = None, *, warnings: bool = True) -> list[str]:
        """One line each for root, ground, locked joints and every warning (for tables), wrapped to ``width``.

        ``warnings=False``: one line counting them instead (the CLI prints them on stderr).
        """
        if self.ground is None:
            ground = "none (the URDF's root is fixed to the world)" if self.root == "world" else "none"
        else:
            g = self.ground
            ground = f"{g.kind} '{g.link}', radius {g.radius_m:.6g} m ({g.source})"
            if g.drive == "differential":
                ground += f"; differential drive, track {g.track_m:.6g} m"
        locked = ", ".join(f"{k}={v:.6g}" for k, v in self.locked.items()) or "none"
        out = [f"root: {self.root}", f"ground: {ground}", f"locked: {locked}"]
        if warnings:
            out += [f"warning: {w}" for w in self.warnings]
        elif self.warnings:
            out.append(f"warnings: {len(self.warnings)}, on stderr")
        if width is None:
            return out
        import textwrap

        return [wrapped for line in out for wrapped in textwrap.wrap(line, width, subsequent_indent="  ",
                                                                     break_on_hyphens=False)]

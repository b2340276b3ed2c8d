"""The nominal robot and its plans: loaded and planned once per process, reused by every trial.

The controllers believe the nominal model; every trial plans its motion on it
(:func:`nominal_plan`) and simulates that plan on a perturbed plant. :func:`prepare` loads the
robot and plans every motion of a study before any worker starts, so that a refused robot or a
failed plan stops the study at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from .study import CONTROL_PERIOD_S, RobotSource, Study, is_two_wheeler, loaded_source, run_length, study_motion

__all__ = ["Nominal", "loaded", "nominal", "nominal_plan", "study_plan", "prepare"]


@dataclass(frozen=True)
class Nominal:
    """A robot as the controllers believe it is: its System, its controllers and its total mass [kg].

    ``controllers`` is None for a two-wheeler that steers: ``simulate`` makes its path follower for each
    plan in the plane (:mod:`shapeplan.loop.differential_controller`), and would not use these.
    """

    system: object
    controllers: tuple
    mass: float


def _source(robot) -> RobotSource:
    return robot if isinstance(robot, RobotSource) else RobotSource.of(robot)


def loaded(robot: "str | RobotSource"):
    """The nominal robot's System, loaded once per process (what :func:`nominal` and the plans use)."""
    return _system(_source(robot))


_system = loaded_source  # one System per source and process, whoever loads it first


def nominal(robot: "str | RobotSource") -> Nominal:
    """The nominal robot (a name or path as :func:`shapeplan.load` takes, or a :class:`RobotSource`),
    loaded once per process, with its controllers."""
    return _nominal(_source(robot))


@lru_cache(maxsize=None)
def _nominal(source: RobotSource) -> Nominal:
    from ..control import design_controllers
    from ...planning.planner import require_properties

    system = _system(source)
    require_properties(system, "exact")  # the controllers need (i)-(xi) as the planner does: refuse first
    model = system.model
    mass = sum(model.inertias[j].mass for j in range(1, model.njoints))
    return Nominal(system, None if is_two_wheeler(system) else design_controllers(system), float(mass))


def nominal_plan(robot: "str | RobotSource", motion: str, method: str = "exact", saved: str | None = None):
    """The plan of motion ``motion`` (:func:`~.study.study_motion`) on the nominal robot, made once per process.

    ``saved``: the path of a saved plan to use instead (checked against the robot).
    """
    return _nominal_plan(_source(robot), motion, method, saved)


@lru_cache(maxsize=None)
def _nominal_plan(source: RobotSource, motion: str, method: str, saved: str | None):
    import warnings

    from ...planning.planner import InitialStateWarning, plan
    from ...planning.saved_plans import check_saved_plan
    from ...planning.shape_plan import ShapePlan
    system = _system(source)
    if saved is not None:
        return check_saved_plan(system, ShapePlan.load(saved), saved)
    with warnings.catch_warnings():
        # circle and figure-8 start moving; the plan's initial state is what the run starts from
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system, study_motion(motion), method, motion=motion)


def study_plan(study: Study, index: int):
    """The plan trial ``index`` of ``study`` runs."""
    return nominal_plan(study.source, study.motion(index), study.method, study.plan)


def prepare(study: Study) -> None:
    """Load the robot and plan every motion of ``study`` here, before any worker starts.

    Raises:
        ModelError, PropertyError, PlanningError: The robot cannot be loaded, is refused, or a motion
            cannot be planned (every trial would fail the same way).
        InputError: A trial would simulate more than ``MAX_ROLLOUT_STEPS`` control periods, or not
            longer than the study's input delay.
    """
    from ...validation import input_delay, simulation_steps

    for index in range(len(study.motions)):  # a refused robot or a failed plan stops here, before any controller
        run = run_length(study_plan(study, index), study.duration, study.laps)
        simulation_steps(run, CONTROL_PERIOD_S)
        input_delay(study.delay, run)
    nominal(study.source)

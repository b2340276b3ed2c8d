"""The closed-loop floor: a plan run by controllers on the full dynamics.

Owns the controllers' design (:mod:`.control`) and the controller a loop steps
(:mod:`.controller`), the simulated plant (:mod:`.plant`) and MuJoCo as a second plant
(:mod:`.mujoco`), the input delay between controller and actuators (:mod:`.delay`), simulation
(:mod:`.simulation`), its result :class:`~.rollout.Rollout`, and
Monte Carlo studies (:mod:`.robustness`).

May import: the floors below it (:mod:`shapeplan.model`, :mod:`shapeplan.properties`,
:mod:`shapeplan.planning`) and the shared modules at the top. Nothing above it (view, cli).
"""

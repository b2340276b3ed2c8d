"""The planning floor: a desired output, and the shape trajectory that produces it.

Owns the trajectories (:mod:`.trajectories`), the double integration of an output acceleration
(:mod:`.integration`; its uniform-grid fast path :mod:`.uniform_integration`), the one resampling of
a quantity along the plan (:mod:`.resampling`), stable inversion (:mod:`.inversion`), the paper's
constant maps (:mod:`.paper_method`), ``plan`` itself (:mod:`.planner`) and its result
:class:`~.shape_plan.ShapePlan`.

May import: the floors below it (:mod:`shapeplan.model`, :mod:`shapeplan.properties`), and
:mod:`shapeplan.errors`, :mod:`shapeplan.formatting`, :mod:`shapeplan.validation`,
:mod:`shapeplan.planners`. Nothing above it (loop, view, cli).
"""

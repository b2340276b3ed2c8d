"""The view floor: plans and rollouts shown, in meshcat (:mod:`.visualize`) and in plots (:mod:`.plots`);
the figure of a robustness study (:mod:`.study_plots`).

The meshcat view is built from the robot's geometry read from its URDF (:mod:`.robot_geometry`),
the frames of a plan or rollout (:mod:`.animation`) on the model it plays on (:mod:`.stage`) and the
camera's framing (:mod:`.camera`).

May import every floor below it. Nothing but the command line imports it.
"""

"""The view floor: plans and rollouts shown, in meshcat (:mod:`.visualize`) and in plots (:mod:`.plots`);
the figure of a robustness study (:mod:`.study_plots`).

May import every floor below it. Nothing but the command line imports it.
"""

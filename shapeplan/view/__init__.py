"""The view floor: plans and rollouts shown, in meshcat (:mod:`.visualize`) and in plots (:mod:`.plots`).

May import every floor below it. Nothing but the command line imports it.
"""

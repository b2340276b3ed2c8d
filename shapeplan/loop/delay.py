"""An input delay: the command a controller computes at t_k reaches the actuators at t_k + delay.

A transport delay on the actuator side (a bus, a motor driver's own loop), which the controller
does not know about. With a controller stepped every ``period`` and ``delay = j period + r``
(``j`` whole periods, ``0 <= r < period``), the input the actuators hold is piecewise constant
and switches only at the arrival times ``t_k + delay``: over the period ``[t_k, t_{k+1})`` they
hold command ``k − j − 1`` on ``[t_k, t_k + r)`` and command ``k − j`` on ``[t_k + r, t_{k+1})``;
commands of negative index are the input the robot starts with.

:class:`DelayLine` is that queue, and :meth:`DelayLine.schedule` cuts a period integrated in
equal steps at the switch, so that every plant integrates each piece with its input held, exactly:
the Pinocchio plant (:mod:`shapeplan.loop.simulation`) takes one Runge–Kutta step per piece,
MuJoCo (:mod:`shapeplan.loop.mujoco.run`) splits the one step the switch falls in.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["DelayLine"]

#: A switch this close to a step's end, relative to the step, is on it: float rounding, not a delay.
_ON_STEP = 1e-9


class DelayLine:
    """The commands in flight between a controller stepped every ``period`` and the actuators.

    Args:
        delay: Transport delay [s], >= 0 (:func:`shapeplan.validation.input_delay` checks a caller's).
        period: The controller's period [s]; one command is pushed per period, in order.
        initial: The input the actuators hold until the first command arrives, (m,).

    Attributes:
        whole: ``j``, whole periods in the delay.
        offset: ``r`` [s], the rest, in ``[0, period)``: where in each period the input switches
            (0: at its start, so a period holds one command).
    """

    def __init__(self, delay: float, period: float, initial: np.ndarray):
        self.delay, self.period = float(delay), float(period)
        ratio = self.delay / self.period
        whole = round(ratio)
        if abs(ratio - whole) <= _ON_STEP * max(1.0, ratio):
            self.whole, self.offset = int(whole), 0.0
        else:
            self.whole = int(math.floor(ratio))
            self.offset = self.delay - self.whole * self.period
        held = np.array(initial, float)
        self._queue = deque(held.copy() for _ in range(self.whole + 1))

    def push(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Take the command (m,) of the period now starting at t_k; returns ``(held, arriving)``.

        ``held`` acts on ``[t_k, t_k + offset)``, ``arriving`` on ``[t_k + offset, t_{k+1})`` (with
        ``offset`` 0, ``arriving`` on the whole period). With no delay, ``arriving`` is ``command``.
        """
        queue = self._queue
        queue.append(np.array(command, float))
        return queue.popleft(), queue[0]

    def schedule(self, steps: int, step: float) -> tuple[tuple[int, float, int], ...]:
        """A period made of ``steps`` equal steps of ``step`` [s], cut at the switch.

        Returns runs ``(count, length [s], which)``: ``count`` steps of ``length`` with the input
        ``(held, arriving)[which]`` of :meth:`push`, in time order, their lengths summing to the
        period. The switch at ``offset`` falls on a step boundary or splits one step in two.
        """
        before = self.offset / step
        whole = round(before)
        if abs(before - whole) <= _ON_STEP * max(1.0, before):
            runs = [(whole, step, 0), (steps - whole, step, 1)]
        else:
            whole = math.floor(before)
            part = self.offset - whole * step
            runs = [(whole, step, 0), (1, part, 0), (1, step - part, 1), (steps - whole - 1, step, 1)]
        return tuple(run for run in runs if run[0] > 0)

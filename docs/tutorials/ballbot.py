# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Ballbot: the paper's robot
#
# The CMU ballbot of the seed paper: a 51.66 kg body balancing on a 0.1058 m ball, driven by
# two motors between ball and body (parameters and sources in `robots/README.md`). This page
# checks it, plans the paper's circle, simulates the paper's Fig. 11 — tracking that circle
# from rest — and plays the simulation back. It is executed when the site is built.
#
# ## Check

# %%
import warnings

import numpy as np

import shapeplan
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.view.plots import plot_plan, plot_rollout
from shapeplan.loop.simulation import simulate
from shapeplan.planning.trajectories import paper_motion

system = shapeplan.load("ballbot")
report = shapeplan.check(system)
print(report.table())
assert report.holds

# %% [markdown]
# The motors act between ball and body, so in joint coordinates the inputs torque both ball
# and lean; the loader's change of coordinates makes the external variables the *motor
# angles* (ball angle minus lean) and the input matrix `[I; 0]` (see
# {doc}`../concepts`):

# %%
print("\n".join(system.coordinates.describe()))
print("F' =", system.F.tolist())

# %% [markdown]
# ## Plan
#
# The paper's circle: `x = R sin ωt`, `y = R (1 − cos ωt)`, `R = 2 m`, `ω = π/10 rad/s`,
# one revolution in 20 s. It is periodic, so the exact planner solves one period with
# periodic boundary conditions. The circle starts *moving* (0.63 m/s at t = 0), and the
# planner says so with an `InitialStateWarning`: the errors it reports assume the robot is
# already on the circle.

# %%
circle = paper_motion("circle")
with warnings.catch_warnings(record=True) as said:  # printed below as the CLI prints them
    warnings.simplefilter("always", InitialStateWarning)
    exact = plan(system, circle, motion="circle")
    paper = plan(system, circle, "paper", motion="circle")
for w in dict.fromkeys(str(w.message) for w in said):
    print("warning:", w)
for p in (exact, paper):
    print(f"{p.method:5s}: physical RMSE {p.rmse_m:.2e} m (max {p.max_error_m:.2e} m), "
          f"peak lean {np.degrees(p.max_shape_rad):.2f} deg, "
          f"peak torque {p.max_torque:.1f} N m, {1e3 * p.plan_time_s:.0f} ms")

# %% [markdown]
# A constant-speed circle needs a constant centripetal acceleration `R ω²` pointing to the
# centre, hence a constant lean of the same size in the rotating frame: in the fixed frame
# the two lean angles are sinusoids 90° apart. The exact plan is exact to rounding; the
# paper's constant-map plan (maps tied) comes close, with the errors printed above.

# %%
fig = plot_plan(exact, system)

# %% [markdown]
# ## Simulate: the paper's Fig. 11
#
# The robot starts **at rest**, upright, at the circle's starting point — not on the plan,
# which wants 0.63 m/s there. The balancing LQR tracks the planned lean plus the outer
# loop's compensation, and the output converges to the circle (25 s of simulated time,
# control at 500 Hz on the full Pinocchio dynamics).

# %%
rollout = simulate(system, exact, start="rest", duration=25.0)
print(rollout.message)
print(f"error below 1 cm after {rollout.settle_time_s:.1f} s; "
      f"largest error {rollout.max_error_m:.3f} m, at the end {rollout.error[-1]:.1e} m")
print(f"peak lean {np.degrees(rollout.max_shape_rad):.1f} deg, "
      f"peak torque {rollout.max_torque:.1f} N m")
assert rollout.balanced

# %%
fig = plot_rollout(rollout, system)

# %% [markdown]
# ## Playback
#
# {func}`shapeplan.view.visualize.write_html` writes the rollout as a self-contained meshcat page
# that plays offline: drag to orbit, scroll to zoom; "Open Controls" has the animation's
# play, pause and time. The docs build copies `docs/_playback/` into the site.

# %%
from pathlib import Path

from shapeplan.view.visualize import write_html

playback = Path("../_playback/playback")  # copied into the site by the docs build (conf.py)
playback.mkdir(parents=True, exist_ok=True)
html = write_html(system, rollout, playback / "ballbot.html")
print(f"wrote {html.name}: {html.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-ballbot" src="../playback/ballbot.html" title="ballbot playback" width="100%" height="480"
#   style="border: 1px solid #ccc"></iframe>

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
# # Cart-pole in x and y: a path from waypoints
#
# The same cart and pole as {doc}`cartpole` (Barto et al. 1983), now on an x–y gantry with
# a two-axis passive hinge: two inputs (forces on `cart_x` and `cart_y`, declared by
# `<transmission>` elements), two pole angles. The x stage is idealised as massless so that
# both directions see the same 1.1 kg (`robots/README.md`). This page plans a path given
# as waypoints — what a global planner hands over — and simulates it on a robot whose
# masses and inertias are 10 % off the model, with noisy sensors. It is executed when the
# site is built.
#
# ## Check

# %%
import numpy as np

import shapeplan
from shapeplan.planning.planner import plan
from shapeplan.view.plots import plot_plan, plot_rollout
from shapeplan.loop.simulation import simulate
from shapeplan.planning.trajectories import NonicSpline

system = shapeplan.load("cartpole3d")
report = shapeplan.check(system)
print(report.table())
assert report.holds

# %% [markdown]
# ## A path through waypoints
#
# {class}`~shapeplan.planning.trajectories.nonic_spline.NonicSpline` interpolates the waypoints with a degree-9
# spline, at rest at both ends and C⁴ everywhere (the planner needs the desired path's
# derivatives up to the fourth — the paper's "future work" of time-parametrising a global
# planner's path). Without explicit times it allocates them by chord length and scales the
# time axis so that the peak speed or the peak acceleration reaches its limit.

# %%
waypoints = [[0.0, 0.0], [1.0, 0.0], [1.5, 0.5], [1.5, 1.5]]  # [m]
path = NonicSpline(waypoints, max_speed=0.6, max_acceleration=0.8)
print(f"duration {path.duration:.2f} s, knot times {np.round(path.times, 2).tolist()} s")
print(f"peak speed {path.peak_speed:.2f} m/s, "
      f"peak acceleration {path.peak_acceleration:.2f} m/s^2")

# %% [markdown]
# ## Plan, both ways

# %%
exact = plan(system, path, motion="waypoints")
paper = plan(system, path, "paper", motion="waypoints")
for p in (exact, paper):
    print(f"{p.method:5s}: physical RMSE {p.rmse_m:.1e} m (max {p.max_error_m:.1e} m), "
          f"peak pole angle {np.degrees(p.max_shape_rad):.2f} deg, "
          f"peak force {p.max_torque:.2f} N, grid {p.t[0]:.1f} .. {p.t[-1]:.1f} s")

# %% [markdown]
# The paper's constant maps cannot pre-actuate (its shape is `K ÿ_d(t)`, zero before the
# motion starts), so it misses by about a centimetre; the exact plan leans before the motion and
# tracks to the iteration tolerance.

# %%
fig = plot_plan(exact, system)

# %% [markdown]
# ## Simulate a robot that is not the model
#
# The plant's masses, inertias and centre-of-mass offsets are 10 % larger than the model the
# plan and the controllers were made from, and every measured coordinate has Gaussian noise
# of 0.1 mm or 0.1 mrad (velocities ten times that; the noise is seeded). The feedback
# absorbs both.

# %%
rollout = simulate(system, exact, mismatch=0.1, noise=1e-4, seed=0)
print(rollout.message)
print(f"simulated {rollout.t[-1] - rollout.t[0]:.1f} s: "
      f"RMSE {rollout.rmse_m * 100:.2f} cm, "
      f"largest error {rollout.max_error_m * 100:.2f} cm, "
      f"at the end {rollout.error[-1] * 1000:.2f} mm")
assert rollout.balanced

# %%
fig = plot_rollout(rollout, system)

# %% [markdown]
# ## Playback of the plan
#
# {func}`~shapeplan.view.visualize.write_html` accepts a plan as well as a rollout; here, the
# plan itself — pre-actuation included.

# %%
from pathlib import Path

from shapeplan.view.visualize import write_html

playback = Path("../_playback/playback")  # copied into the site by the docs build (conf.py)
playback.mkdir(parents=True, exist_ok=True)
html = write_html(system, exact, playback / "cartpole3d.html")
print(f"wrote {html.name}: {html.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-cartpole3d" src="../playback/cartpole3d.html" title="3D cart-pole playback" width="100%" height="480"
#   style="border: 1px solid #ccc"></iframe>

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
# # Wheeled inverted pendulum: a motor between wheel and body
#
# A planar two-wheeled balancing robot (Segway-like; representative values of a
# research-scale robot, `robots/README.md`): 0.08 m wheels, a 6 kg body whose centre of
# mass is 0.30 m above the axle, one motor between wheel and body with a nominal 10 N m.
# Two things about it cannot be said in URDF, and live in its sidecar
# `wheeled_pendulum.shapeplan.toml` (see {doc}`own_urdf`): the rolling constraint
# `wheel = base_x / r_w`, and that the motor's torque acts between wheel (rotor) and body
# (stator). This page is executed when the site is built.
#
# ## Check

# %%
import numpy as np

import shapeplan
from shapeplan.planning.planner import plan
from shapeplan.view.plots import plot_plan, plot_rollout
from shapeplan.loop.simulation import Push, simulate
from shapeplan.planning.trajectories import paper_motion

system = shapeplan.load("wheeled_pendulum")
report = shapeplan.check(system)
print(report.table())
assert report.holds

# %% [markdown]
# The motor does work `τ (dwheel − dlean)`; in the independent coordinates `(x, lean)` its
# column is `(1/r_w, −1)`. The loader's change of coordinates makes the external variable the
# *motor angle* `q_x = x / r_w − lean` [rad] and the shape the lean `q_s` [rad], so that the
# motor acts on `q_x` alone. The tracked output is still the axle's ground position,
# `x = r_w (q_x + q_s)`:

# %%
print("\n".join(system.coordinates.describe()))
print("F' =", system.F.tolist())
print(f"output: link '{system.output_link}', y = C q + y0 with C = {system.C.tolist()}")

# %% [markdown]
# ## Plan a quick move
#
# One metre forward in 5 s (the paper's line motion with other parameters; a planar robot
# tracks its x component).

# %%
move = paper_motion("line", goal=(1.0, 0.0), duration=5.0)
p = plan(system, move, motion="1 m in 5 s")
print(f"physical RMSE {p.rmse_m:.1e} m, peak lean {np.degrees(p.max_shape_rad):.2f} deg, "
      f"peak motor torque {p.max_torque:.2f} N m (limit 10 N m)")

# %%
fig = plot_plan(p, system)

# %% [markdown]
# ## Simulate: saturated motor, a shove
#
# The motor saturates at 10 N m, and a horizontal impulse of 2 N s hits the body's centre of
# mass at t = 2 s, in the middle of the move. The whole plan is simulated (15 s, pre- and
# post-actuation included).

# %%
rollout = simulate(system, p, torque_limit=10.0, pushes=[Push(time=2.0, impulse=(2.0,))])
print(rollout.message)
print(f"largest error {rollout.max_error_m * 100:.1f} cm, "
      f"back below 1 cm after {rollout.settle_time_s:.1f} s")
print(f"peak lean {np.degrees(rollout.max_shape_rad):.1f} deg, "
      f"peak torque {rollout.max_torque:.2f} N m")
assert rollout.balanced

# %%
fig = plot_rollout(rollout, system)

# %% [markdown]
# ## Playback

# %%
from pathlib import Path

from shapeplan.view.visualize import write_html

playback = Path("../_playback/playback")  # copied into the site by the docs build (conf.py)
playback.mkdir(parents=True, exist_ok=True)
html = write_html(system, rollout, playback / "wheeled_pendulum.html")
print(f"wrote {html.name}: {html.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-wheeled_pendulum" src="../playback/wheeled_pendulum.html" title="wheeled pendulum playback" width="100%" height="480"
#   style="border: 1px solid #ccc"></iframe>

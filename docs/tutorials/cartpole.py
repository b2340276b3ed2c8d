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
# # Cart-pole: the classic benchmark
#
# The planar cart-pole with the parameters of Barto, Sutton & Anderson (1983): a 1 kg cart
# pushed by a force of at most 10 N, a 0.1 kg uniform pole 1 m long on a passive hinge
# (`robots/README.md`). The URDF declares the cart force with a `<transmission>` on
# `cart_x`; in a file with transmissions every other joint is passive, so no sidecar is
# needed. This page is executed when the site is built.
#
# ## Check

# %%
import numpy as np

import shapeplan
from shapeplan.model.output_form import output_linearization
from shapeplan.planning.planner import plan
from shapeplan.view.plots import plot_plan, plot_rollout
from shapeplan.loop.simulation import Push, simulate
from shapeplan.planning.trajectories import paper_motion

system = shapeplan.load("cartpole")
report = shapeplan.check(system)
print(report.table())
assert report.holds

# %% [markdown]
# The force already acts on the cart alone, so the decoupled coordinates are the joint
# coordinates themselves: `q_x` is the cart position [m], `q_s` the pole angle [rad].

# %%
print("\n".join(system.coordinates.describe()))
print("output: link", system.output_link, "axes", system.output_axes)

# %% [markdown]
# ## Plan
#
# The paper's straight line, (0, 0) → (2, 2) m in 10 s with a rest-to-rest nonic; a planar
# robot tracks its x component, so the cart moves 2 m. Exact stable inversion starts the
# plan *before* the motion: the pole must already lean forward when the cart starts to
# accelerate, and leaning it forward takes a small motion of the cart itself. The
# pre-actuation window is `ln(10¹⁰)/λ` with λ the zero-dynamics rate.

# %%
line = paper_motion("line")
p = plan(system, line, motion="line")
lam = output_linearization(system).rates.min()
print(f"lambda = {lam:.3f} 1/s: plan grid {p.t[0]:.2f} s .. {p.t[-1]:.2f} s "
      f"for a motion on [0, {p.duration:g}] s")
print(f"physical RMSE {p.rmse_m:.1e} m, "
      f"peak pole angle {np.degrees(p.max_shape_rad):.2f} deg, "
      f"peak cart force {p.max_torque:.3f} N (limit 10 N)")
for t in (-1.0, -0.5, 0.0):
    k = int(np.argmin(np.abs(p.t - t)))
    print(f"  t = {t:+.1f} s: pole {np.degrees(p.q_s[k, 0]):.4f} deg (pre-actuation)")

# %%
fig = plot_plan(p, system)

# %% [markdown]
# ## Simulate, with a push
#
# The plan tracked by the balancing LQR and the outer tracking loop, with the cart force
# saturated at Barto's 10 N, and a horizontal impulse of 0.05 N s on the pole's centre of
# mass at t = 3 s. The whole plan is simulated, pre- and post-actuation included (22 s).

# %%
rollout = simulate(system, p, torque_limit=10.0, pushes=[Push(time=3.0, impulse=(0.05,))])
print(rollout.message)
print(f"largest error {rollout.max_error_m:.3f} m, "
      f"back below 1 cm after {rollout.settle_time_s:.1f} s, "
      f"final error {rollout.final_error_m:.1e} m")
print(f"peak force {rollout.max_torque:.1f} N, "
      f"peak pole angle {np.degrees(rollout.max_shape_rad):.1f} deg")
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
html = write_html(system, rollout, playback / "cartpole.html")
print(f"wrote {html.name}: {html.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-cartpole" src="../playback/cartpole.html" title="cart-pole playback" width="100%" height="480"
#   style="border: 1px solid #ccc"></iframe>

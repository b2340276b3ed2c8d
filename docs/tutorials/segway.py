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
# # Segway: a two-wheeler that steers, along waypoints in the plane
#
# `robots/segway/segway.urdf` is written as a ROS user publishes a self-balancing robot: the
# body `base_link` is the root (no world link, no floating joint), two wheels on `continuous`
# joints each with an effort limit and a `<transmission>`, cylinder collisions turned by
# `rpy="1.5708 0 0"`. No sidecar. Each wheel has its own motor, so the robot steers by
# driving them differently: shapeplan models it in the plane — the axle midpoint `(x, y)`,
# the heading `ψ`, the body's pitch `θ` and both wheel angles, rolling without slip and
# without side slip (nonholonomic: `v = G(q) ν`, `ν = (s, ω, θ̇)`), the constrained dynamics
# from Pinocchio's algorithms on the file's own tree ({mod}`shapeplan.model.differential`).
# This page is executed when the site is built.
#
# ## Check

# %%
import importlib.util
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.loop.simulation import Push, simulate
from shapeplan.model.robots import bundled_urdf
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion
from shapeplan.view.plots import plot_plan, plot_rollout

urdf = bundled_urdf("segway")  # a plain file: shapeplan.load(path) is the same as load("segway")
system = shapeplan.load(urdf)
print("\n".join(system.model_info.lines(90)))
report = shapeplan.check(system)
print(report.table(90))
assert report.holds

# %% [markdown]
# The paper's properties (i)–(xi) are those of the robot driving straight (the external
# variable along the heading, the shape its lean); in the plane two more are checked:
# the constrained dynamics do not depend on where the robot is, which way it heads, or how
# far its wheels have turned, and the pitch's zero dynamics stay hyperbolic at every steady
# speed and yaw rate up to 2 m/s and 2 rad/s. The paper's planner does not apply (the report
# says why: its maps are constant in the world frame, a two-wheeler's lean answers the
# acceleration along its heading), so plans here are the exact planner's.
#
# A yaw rate leans the body: the centrifugal term of the pitch row moves the steady pitch and
# the zero dynamics' rate with it.

# %%
from shapeplan.properties.plane import steady_pitch

drive = system.differential
print(f"track {drive.track_m:.3f} m, wheel radius {drive.radius:.3f} m, wheels "
      + ", ".join(f"{w.joint} ({w.effort_limit:g} N m)" for w in drive.wheels))
for omega in (0.0, 1.0, 2.0):
    theta, roots = steady_pitch(drive, 0.5, omega)
    print(f"s = 0.5 m/s, yaw rate {omega:.0f} rad/s: steady pitch {np.degrees(theta):+.3f} deg, "
          f"zero-dynamics rates {np.sort(roots.real).round(4).tolist()} 1/s")

# %% [markdown]
# ## Plan a path through waypoints
#
# A nonic spline through four waypoints around a corner, at rest at both ends (the
# `waypoints` motion: 0.5 m/s and 0.5 m/s² at most). The heading follows the path's tangent;
# the forward motion along the arc is planned by stable inversion of the pitch dynamics,
# with the yaw rate, the curvature and their rates in them; the yaw torque follows from the
# heading's dynamics. The robot starts facing +y, so it first turns in place to the path's
# first tangent, during the pre-actuation. The error is the axle midpoint's largest distance
# from the path through the forward constrained dynamics.

# %%
waypoints = paper_motion("waypoints", points=((0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (3.0, 3.0)))
p = plan(system, waypoints, motion="waypoints", initial_heading=np.pi / 2)
torques = ", ".join(f"{t:.3f}" for t in p.extra["max_wheel_torque_nm"])
print(p.message)
print(f"path error through the dynamics {p.max_error_m:.1e} m; peak lean {np.degrees(p.max_shape_rad):.2f} deg; "
      f"peak wheel torques {torques} N m; peak yaw rate {p.extra['max_yaw_rate_rad_s']:.3f} rad/s")
assert p.success and p.max_error_m <= 1e-6

# %%
fig = plot_plan(p, system)

# %% [markdown]
# ## Simulate: a heavier robot, late inputs and a shove
#
# The path follower ({mod}`shapeplan.loop.differential_controller`): forward and pitch as on
# the line, heading and cross-track feedback on the difference of the wheel torques. The plant
# is the full constrained dynamics with every mass, inertia and COM offset 10 % larger than
# the controller believes, every input 5 ms late, and a 3 N s push on the body along +x at
# t = 4 s, on the first leg of the path. (A push across the heading moves it much less: the
# wheels do not slip sideways, so the floor takes it.)

# %%
rollout = simulate(system, p, mismatch=0.1, delay=0.005, pushes=[Push(time=4.0, impulse=(3.0, 0.0))])
e = rollout.extra
print(rollout.message)
print(f"cross-track RMS {e['cross_track_rmse_m'] * 1e3:.2f} mm, max {e['cross_track_max_m'] * 1e3:.2f} mm "
      f"over the {rollout.tail_window}; largest over the run {e['cross_track_max_run_m'] * 1e3:.1f} mm (the push)")
print(f"heading RMS {np.degrees(e['heading_rmse_rad']):.3f} deg; peak wheel torque {rollout.max_torque:.2f} N m")
assert rollout.balanced

# %%
fig = plot_rollout(rollout, system)

# %% [markdown]
# ## On MuJoCo
#
# The same plan and controller on MuJoCo's contact physics: the published file compiled by
# MuJoCo, a free body with its two wheel cylinders on a floor, a motor on each wheel joint
# ({mod}`shapeplan.loop.mujoco.differential`). What MuJoCo adds that the model does not: the
# wheels' rolling resistance, the contact's compliance, and the scrub of a wide wheel turning
# about the vertical.

# %%
if importlib.util.find_spec("mujoco") is not None:
    on_mujoco = simulate(system, p, engine="mujoco")
    m = on_mujoco.extra
    print(on_mujoco.message)
    print(f"MuJoCo: cross-track max {m['cross_track_max_m'] * 1e3:.2f} mm over the {on_mujoco.tail_window}, "
          f"largest contact-point speed {m['max_slip_speed_m_s'] * 1e3:.1f} mm/s")
    assert on_mujoco.balanced
else:
    print("mujoco is not installed: pip install 'shapeplan[mujoco]'")

# %% [markdown]
# ## Playback
#
# Both wheels spin at their own rates: the outer wheel of a turn faster.

# %%
from shapeplan.view.visualize import write_html

playback = Path("../_playback/playback")  # copied into the site by the docs build (conf.py)
playback.mkdir(parents=True, exist_ok=True)
html = write_html(system, rollout, playback / "segway.html")
print(f"wrote {html.name}: {html.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-segway" src="../playback/segway.html" title="segway playback" width="100%" height="480"
#   style="border: 1px solid #ccc"></iframe>
#
# The same on the command line:
#
# ```bash
# shapeplan check segway
# shapeplan plan segway waypoints --points '0,0;2,0;3,1;3,3' --html segway.html
# shapeplan simulate segway figure8 --mismatch 0.1 --delay 0.005 --json
# shapeplan simulate segway figure8 --engine mujoco --json
# ```

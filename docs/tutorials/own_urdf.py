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
# # Bring your own URDF
#
# shapeplan plans for any URDF whose robot is in the paper's class. This page writes a URDF
# for a robot that is not bundled — a trolley on a rail balancing a rod on a passive hinge —
# checks it, reads why it fails, fixes the model, checks again and plans. Then it explains
# the sidecar, for what URDF cannot say, with the wheeled pendulum as the example. Every
# file is written to a temporary folder when the site is built, and every output below is
# what the library printed then.
#
# ## A URDF for a new robot
#
# The parameters are chosen for this page: a 4 kg trolley (a 0.5 × 0.3 × 0.2 m box) on a
# rail along x, and a 0.8 kg uniform rod 1.2 m long (radius 0.02 m) on a hinge 0.1 m above
# the trolley's centre, measured from upright. Inertias are those of the box and the rod
# about their centres of mass: box `m (b² + c²) / 12` and so on, rod `m L² / 12` across and
# `m a² / 2` along. Both joints carry a `<limit>` with an `effort`, as a URDF copied from a
# template often does.

# %%
import tempfile
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.dynamic_constraint import output_linearization
from shapeplan.planner import plan
from shapeplan.plots import plot_plan
from shapeplan.trajectories import paper_motion

URDF = """<?xml version="1.0"?>
<robot name="trolley">
  <link name="world"/>
  <joint name="slide" type="prismatic">
    <parent link="world"/>
    <child link="trolley"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="1 0 0"/>
    <limit lower="-50" upper="50" effort="40" velocity="5"/>
  </joint>
  <link name="trolley">
    <inertial>
      <mass value="4.0"/>
      <inertia ixx="0.043333" ixy="0" ixz="0" iyy="0.096667" iyz="0" izz="0.113333"/>
    </inertial>
    <visual><geometry><box size="0.5 0.3 0.2"/></geometry></visual>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="trolley"/>
    <child link="rod"/>
    <origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="5" velocity="10"/>
  </joint>
  <link name="rod">
    <inertial>
      <origin xyz="0 0 0.6"/>
      <mass value="0.8"/>
      <inertia ixx="0.096" ixy="0" ixz="0" iyy="0.096" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.6"/>
      <geometry><cylinder radius="0.02" length="1.2"/></geometry>
    </visual>
  </link>
</robot>
"""

workdir = tempfile.TemporaryDirectory(prefix="shapeplan-docs-")  # removed when the kernel exits
folder = Path(workdir.name)
urdf = folder / "trolley.urdf"
urdf.write_text(URDF)
system = shapeplan.load(urdf)
print(system)
print(shapeplan.check(system).table())

# %% [markdown]
# ## Reading the verdict
#
# Two properties fail, and the reasons say why: **2 inputs** (`slide`, `hinge`) for 2
# coordinates. The file has no `<transmission>` and no sidecar, so the loader fell back on
# its last rule — every joint whose `<limit effort>` is not 0 has a motor — and the hinge's
# `effort="5"` made it a motor. A robot with a motor on every joint is fully actuated: there
# is nothing to balance, and it is not in the paper's class (property ii needs `n = 2m`).
#
# Where actuation comes from, in order of authority:
#
# 1. `shapeplan.load(path, actuated=[...])` (`shapeplan check --actuated j1,j2`): exactly
#    those joints;
# 2. `<transmission>` elements in the URDF and `[[actuator]]` entries in the sidecar: in a
#    file with either, every other movable joint is passive;
# 3. otherwise every 1-DoF joint whose `<limit effort>` is not 0.
#
# So there are three fixes. To try an idea, override on the command line or in Python:

# %%
print(shapeplan.check(shapeplan.load(urdf, actuated=["slide"])).table().splitlines()[-1])

# %% [markdown]
# To fix the model itself, either say the hinge has no motor (`effort="0"`, what the bundled
# robots do for passive joints), or declare the real actuator with a ros_control
# `<transmission>` on `slide` (what the bundled cart-poles do). Here, the first:

# %%
urdf.write_text(URDF.replace('effort="5"', 'effort="0"'))  # the hinge has no motor
system = shapeplan.load(urdf)
report = shapeplan.check(system)
print(report.table())
assert report.holds

# %% [markdown]
# The rail force acts on the trolley alone, so the coordinates need no change (`q_x` is
# the trolley position, `q_s` the rod angle); the tracked output is the ground position of
# the trolley. The zero-dynamics rate λ and the static lean per acceleration `K⁰`:

# %%
lin = output_linearization(system)
print("\n".join(system.coordinates.describe()))
print("output: link", system.output_link, "axes", system.output_axes)
print(f"lambda = {lin.rates.min():.3f} 1/s, K0 = {lin.K0[0, 0]:.4f} rad per m/s^2")

# %% [markdown]
# ### Another way to fail: a track on a slope
#
# The checker's verdicts are physical. Tilt the rail by about 5.7° (axis `(0.995, 0, 0.0998)`)
# and moving the trolley changes its potential energy: property (iii) fails, and the reason
# says so.

# %%
import textwrap

passive = URDF.replace('effort="5"', 'effort="0"')
slope = folder / "trolley_on_a_slope.urdf"
slope.write_text(passive.replace('<axis xyz="1 0 0"/>', '<axis xyz="0.995 0 0.0998"/>'))
on_slope = shapeplan.check(shapeplan.load(slope))
for p in on_slope.failing():
    print(textwrap.fill(f"({p.id}) {p.title}: {p.reason}", 88))

# %% [markdown]
# ## Plan
#
# The fixed trolley passes, so it plans like any bundled robot: 1.5 m in 6 s, rest to rest.

# %%
p = plan(system, paper_motion("line", goal=(1.5, 0.0), duration=6.0), motion="1.5 m in 6 s")
print(f"physical RMSE {p.rmse_m:.1e} m, "
      f"peak rod angle {np.degrees(p.max_shape_rad):.2f} deg, "
      f"peak rail force {p.max_torque:.2f} N")
print(f"plan grid {p.t[0]:.2f} .. {p.t[-1]:.2f} s (pre- and post-actuation)")

# %%
fig = plot_plan(p, system)

# %% [markdown]
# (sidecar)=
# ## The sidecar: what URDF cannot say
#
# Two things a balancing robot needs are outside URDF:
#
# - a motor whose torque acts **between two bodies** (ball and body, wheel and body):
#   `<transmission>` names one joint per actuator;
# - a **rolling constraint** that `<mimic>` cannot express because of joint order or joint
#   type — a continuous wheel (Pinocchio `nq = 2`) following a prismatic base (`nq = 1`).
#
# Those go in an optional TOML file beside the URDF, named after it: `<stem>.shapeplan.toml`
# (`wheeled_pendulum.urdf` → `wheeled_pendulum.shapeplan.toml`). `shapeplan.load` picks it up
# by itself; `load(path, spec=...)` or `--spec FILE` names another. Its keys (see
# {mod}`shapeplan.spec`):
#
# | key | meaning |
# |---|---|
# | `output_link` | the link whose ground-plane position is the tracked output (optional) |
# | `[[coupling]]` `joint`, `follows`, `multiplier`, `offset` | `q[joint] = multiplier * q[follows] + offset`, the same meaning as `<mimic>` |
# | `[[actuator]]` `name`, `joints` | an input whose torque does virtual work `τ Σ_j c_j dq_j`, with `joints = { name = c_j, ... }` |
#
# The bundled wheeled pendulum's sidecar:
#
# ```{literalinclude} ../../robots/wheeled_pendulum/wheeled_pendulum.shapeplan.toml
# :language: toml
# ```
#
# What it buys: the same URDF, copied to a folder **without** its sidecar, is a different
# robot — the wheel rolls freely instead of with the base, and the wheel and the lean each
# get a motor of their own from their `effort`:

# %%
from shapeplan.robots import bundled_urdf

bundled = bundled_urdf("wheeled_pendulum")  # robots/wheeled_pendulum/wheeled_pendulum.urdf
wheeled = folder / bundled.name
wheeled.write_text(bundled.read_text())
print(shapeplan.check(shapeplan.load(wheeled)).table())

# %% [markdown]
# Put the sidecar beside it and every property holds; the motor between wheel and body
# becomes a motor on the *motor angle* `x / r_w − lean` after the change of coordinates:

# %%
sidecar_text = bundled.with_name("wheeled_pendulum.shapeplan.toml").read_text()
sidecar = folder / "wheeled_pendulum.shapeplan.toml"
sidecar.write_text(sidecar_text)
system = shapeplan.load(wheeled)
print(shapeplan.check(system).table().splitlines()[-1])
print("\n".join(system.coordinates.describe()))

# %% [markdown]
# Mistakes in a sidecar are errors that name the file, the line, the entry and the valid
# choices:

# %%
sidecar.write_text(sidecar_text.replace('follows = "base_x"', 'follows = "base"'))
try:
    shapeplan.load(wheeled)
except shapeplan.SpecError as error:
    print(f"{type(error).__name__}: {error}")

# %% [markdown]
# ### The checker checks the model you wrote
#
# A wrong actuation that still describes a robot of the class passes. Write the motor as if
# it drove the wheel against the ground (`joints = { wheel = 1.0 }`, no reaction on the body)
# and every property holds — but it is another robot, with another `K⁰`: the lean needed
# for an acceleration is not the same. Only the sidecar's author knows where the stator is.

# %%
between = "joints = { wheel = 1.0, lean = -1.0 }"
sidecar.write_text(sidecar_text.replace(between, "joints = { wheel = 1.0 }"))
grounded = shapeplan.load(wheeled)
print(shapeplan.check(grounded).table().splitlines()[-1])
for label, robot in (("between wheel and body", system), ("grounded", grounded)):
    print(f"K0, motor {label}: {output_linearization(robot).K0[0, 0]:.4f} rad per m/s^2")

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
# # Rolling couplings: a wheel joint measured relative to the body
#
# The bundled {doc}`wheeled_pendulum` hangs its wheel from the axle, so its wheel joint is
# the wheel's angle *relative to the ground* and rolling reads `wheel = base_x / r_w`. Most
# published two-wheelers hang the wheel from the body instead (`base_link → wheel_joint →
# wheel_link`): then the joint measures the wheel's angle *relative to the body*, and rolling
# reads
#
# ```
# wheel = base_x / r_w − lean
# ```
#
# A sidecar coupling may follow several joints for exactly this:
#
# ```toml
# [[coupling]]
# joint = "wheel"
# follows = { base_x = 12.5, lean = -1.0 }   # 1 / r_w [1/m], and minus the body's lean
# ```
#
# This page builds the same robot both ways, and shows the trap of the one-leader form
# `follows = "base_x"`: every property still holds, and the planner's gain K⁰ is wrong. It
# is executed when the site is built.

# %%
import tempfile
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion

URDF = """<?xml version="1.0"?>
<robot name="wheel_on_body">
  <link name="world"/>
  <joint name="base_x" type="prismatic">
    <parent link="world"/><child link="axle"/><origin xyz="0 0 0.08"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="4"/>
  </joint>
  <link name="axle"/>
  <joint name="lean" type="revolute">
    <parent link="axle"/><child link="body"/><axis xyz="0 1 0"/>
    <limit lower="-1.57" upper="1.57" effort="0" velocity="20"/>
  </joint>
  <link name="body">
    <inertial><origin xyz="0 0 0.30"/><mass value="6.0"/>
      <inertia ixx="0.17" ixy="0" ixz="0" iyy="0.1322" iyz="0" izz="0.0522"/></inertial>
  </link>
  <joint name="wheel" type="continuous">
    <parent link="body"/><child link="wheel"/><axis xyz="0 1 0"/>
    <limit effort="10" velocity="50"/>
  </joint>
  <link name="wheel">
    <inertial><mass value="1.0"/>
      <inertia ixx="0.034075" ixy="0" ixz="0" iyy="0.0032" iyz="0" izz="0.034075"/></inertial>
  </link>
</robot>
"""
MOTOR = '\n[[actuator]]\nname = "motor"\njoints = { wheel = 1.0 }   # the joint torque acts between wheel and body\n'
RIGHT = 'output_link = "axle"\n[[coupling]]\njoint = "wheel"\nfollows = { base_x = 12.5, lean = -1.0 }\n' + MOTOR
TRAP = 'output_link = "axle"\n[[coupling]]\njoint = "wheel"\nfollows = "base_x"\nmultiplier = 12.5\n' + MOTOR

folder = Path(tempfile.mkdtemp())
(folder / "wheel_on_body.urdf").write_text(URDF)
(folder / "right.shapeplan.toml").write_text(RIGHT)
(folder / "trap.shapeplan.toml").write_text(TRAP)

systems = {
    "bundled wheeled_pendulum": shapeplan.load("wheeled_pendulum"),
    "wheel on body, follows = { base_x = 12.5, lean = -1.0 }": shapeplan.load(
        folder / "wheel_on_body.urdf", spec=folder / "right.shapeplan.toml"),
    'wheel on body, follows = "base_x" (the trap)': shapeplan.load(
        folder / "wheel_on_body.urdf", spec=folder / "trap.shapeplan.toml"),
}

# %% [markdown]
# ## Every property holds, both ways
#
# The checker cannot tell the trap from the right model: both are valid balancing robots of
# the class, just not the same robot.

# %%
reports = {name: shapeplan.check(s) for name, s in systems.items()}
for name, report in reports.items():
    print(f"{name:58s} all properties hold: {report.holds}")

# %% [markdown]
# ## The dynamics, and K⁰
#
# The right coupling reproduces the bundled robot's inertia matrix, bias and gravity to
# rounding at random states. The trap makes the wheel turn with the body when the robot
# leans in place, which adds the wheel's spin inertia to the lean and couples it to the
# motion: K⁰ of property (viii), the lean that holds an acceleration of the external variable
# (`q_s ≈ K⁰ q̈_x`, METHOD.md eq. 15), comes out wrong.

# %%
rng = np.random.default_rng(0)
q = rng.uniform(-0.5, 0.5, size=(8, 2))
bundled = systems["bundled wheeled_pendulum"]
for name, s in list(systems.items())[1:]:
    dM = np.abs(s.mass_matrix(q) - bundled.mass_matrix(q)).max()
    dG = np.abs(s.gravity(q) - bundled.gravity(q)).max()
    print(f"{name:58s} max |dM| = {dM:.1e}, max |dG| = {dG:.1e}")

K0 = {name: r["viii"].evidence["K0"][0][0] for name, r in reports.items()}
ref = K0["bundled wheeled_pendulum"]
print()
for name, k in K0.items():
    print(f"{name:58s} K0 = {k:.6f}  ({100 * (k - ref) / ref:+.1f} % against the bundled robot)")

# %% [markdown]
# ## What the trap does to a plan
#
# One metre in 5 s, planned on each model. The planner is exact on the model it is given,
# so the trap's plan reports a tiny error too — for a robot that does not exist. Its lean
# is the wrong one for the real robot.

# %%
move = paper_motion("line", goal=(1.0, 0.0), duration=5.0)
for name, s in systems.items():
    p = plan(s, move, motion="1 m in 5 s")
    print(f"{name:58s} peak lean {np.degrees(p.max_shape_rad):6.3f} deg, "
          f"peak torque {p.max_torque:5.3f} N m, reported RMSE {p.rmse_m:.1e} m")

# %% [markdown]
# The rule: write down what the joint measures. A wheel joint whose parent is the body
# measures the wheel relative to the body, so its coupling follows the ground coordinate
# *and* every joint between the ground coordinate and the wheel's parent.

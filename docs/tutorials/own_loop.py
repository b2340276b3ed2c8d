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
# # Run the plan in your own loop
#
# A plan is useful when it runs on the robot or in the simulator you already have. This page
# drives a published-style ballbot (a pybullet file: a free body on a ball under a spherical
# joint, see {doc}`own_urdf`) in **MuJoCo**, from outside, with nothing but shapeplan's public
# API: the state in the URDF's own terms goes in, the controller steps, the efforts on the
# URDF's joints come out. MuJoCo's contact does the rolling; nothing of shapeplan's model is
# in the loop but the controller. This page is executed when the site is built with `mujoco`
# installed (`pip install 'shapeplan[mujoco]'`).
#
# The order every period: **read** the state (after the simulator's kinematics are current:
# MuJoCo's `mj_step` leaves positions one step stale until `mj_forward`), **step** the
# controller, **apply** its inputs, **advance** the simulator by the control period.

# %%
import time

import matplotlib.pyplot as plt
import mujoco
import numpy as np

import shapeplan
from shapeplan.loop.mujoco.scene import build_scene

system = shapeplan.load("urdfs/pybullet_ballbot.urdf", actuated=["ball_joint"])
plan = shapeplan.plan(system, shapeplan.paper_motion("circle"))
print(f"planned: physical error {plan.max_error_m:.1e} m, peak lean {np.degrees(plan.max_shape_rad):.1f} deg")

# %% [markdown]
# ## The robot in MuJoCo
#
# `build_scene` compiles the file with MuJoCo (its inertias as written), on a floor with
# rolling friction. Any MuJoCo model of the same robot would do: the loop below reads only
# MuJoCo's own state and applies a torque between ball and body.

# %%
scene = build_scene(system, timestep=0.001)
model, data = scene.model, mujoco.MjData(scene.model)
free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
body, ball = model.jnt_bodyid[free], model.body("ball").id
qa, va = model.jnt_qposadr[free], model.jnt_dofadr[free]
ball_q, ball_v = model.joint("ball_joint").qposadr[0], model.joint("ball_joint").dofadr[0]
data.ctrl[:] = 0.0  # the loop applies its own torques

# %% [markdown]
# ## Start where the plan starts
#
# `system.urdf_state(q, q̇)` is the planned state as the file names it: the ball joint's
# quaternion (x, y, z, w) and angular velocity (in the body's frame), the body's pose and
# twist (world frame). MuJoCo wants its quaternions (w, x, y, z), a free joint's angular
# velocity in the body's frame.

# %%
start = system.urdf_state(plan.q[0], plan.dq[0])
R0 = start.root_pose[:3, :3]
data.qpos[qa : qa + 3] = start.root_pose[:3, 3]
mujoco.mju_mat2Quat(data.qpos[qa + 3 : qa + 7], R0.ravel())
data.qvel[va : va + 3] = start.root_twist[:3]
data.qvel[va + 3 : va + 6] = R0.T @ start.root_twist[3:]
x, y, z, w = start.positions["ball_joint"]
data.qpos[ball_q : ball_q + 4] = w, x, y, z
data.qvel[ball_v : ball_v + 3] = start.velocities["ball_joint"]

# %% [markdown]
# ## The loop
#
# `system.state_from_urdf(..., yaw="drop")` turns MuJoCo's state into the System's
# Pinocchio state: the System has no yaw, and a free body in a simulator always spins and
# sinks a little. `ctrl.step` returns the two inputs; `system.urdf_efforts` says what they
# are on the file's joints: for the ball joint a torque on the ball (its reaction on the
# body) in the body's frame, at the current lean.

# %%
ctrl = shapeplan.Controller(system, plan, control_period=0.002)
ctrl.reset(t0=plan.t[0])
period, substeps = 0.002, 2
t, log = plan.t[0], []
wall = time.perf_counter()
for k in range(int(plan.duration / period)):  # one lap
    mujoco.mj_forward(model, data)  # read only once the kinematics are current
    R = data.xmat[body].reshape(3, 3)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, data.xpos[body]
    twist = np.concatenate([data.qvel[va : va + 3], R @ data.qvel[va + 3 : va + 6]])
    w, x, y, z = data.qpos[ball_q : ball_q + 4]
    q_pin, v_pin = system.state_from_urdf({"ball_joint": np.array([x, y, z, w])},
                                          {"ball_joint": data.qvel[ball_v : ball_v + 3].copy()},
                                          root_pose=pose, root_twist=twist, yaw="drop")
    tau = ctrl.step(t, q_pin, v_pin)  # step
    q_sys, _ = system.coordinates_of(q_pin, v_pin)
    torque = R @ system.urdf_efforts(tau, q_sys)["ball_joint"]  # apply: body frame -> world
    data.xfrc_applied[:] = 0.0
    data.xfrc_applied[ball, 3:], data.xfrc_applied[body, 3:] = torque, -torque
    log.append((t, *data.xpos[ball][:2], *plan.sample([t])["y"][0], *tau))
    for _ in range(substeps):  # advance
        mujoco.mj_step(model, data)
    t += period
log = np.array(log)
error = np.linalg.norm(log[:, 1:3] - log[:, 3:5], axis=1)
half = log.shape[0] // 2
print(f"{log.shape[0]} periods in {time.perf_counter() - wall:.1f} s of wall time")
print(f"tracking error: max {error.max() * 1e3:.2f} mm, max over the second half-lap {error[half:].max() * 1e3:.2f} mm")
assert error[half:].max() < 2e-3

# %% [markdown]
# The error is MuJoCo's, not the plan's: its contact has rolling resistance (about
# 0.05 N·m against the ball) and compliance that the model does not, which the controller's
# integral action absorbs; `simulate(..., engine="mujoco")` runs the same loop for every
# bundled robot (see {doc}`../concepts`).

# %%
fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
top.plot(log[:, 0], log[:, 3], "k--", label="planned x")
top.plot(log[:, 0], log[:, 1], label="MuJoCo x")
top.plot(log[:, 0], log[:, 4], "k:", label="planned y")
top.plot(log[:, 0], log[:, 2], label="MuJoCo y")
top.set_ylabel("ball position [m]")
top.legend(loc="upper right")
bottom.plot(log[:, 0], log[:, 5], label=system.coordinates.actuators[0])
bottom.plot(log[:, 0], log[:, 6], label=system.coordinates.actuators[1])
bottom.set_xlabel("t [s]")
bottom.set_ylabel("input torque [N m]")
bottom.legend(loc="upper right")
fig.tight_layout()

# %% [markdown]
# ## A two-wheeler that steers
#
# A two-wheeler with a motor on each wheel (here the bundled `segway`) loads with a drive in the
# plane, `system.differential`, and its plans steer: their inputs are the left and right wheel
# torques [N m] about the axle, forward positive. The order of calls is the same, on the drive's
# state: `system.state_from_urdf` reads the wheel joints' angles and rates and the body's pose and
# twist into the drive's Pinocchio configuration and velocity (the heading is a coordinate; the
# axle's roll and height off the floor, which the model does not have, are dropped up to
# `max_roll` and `max_height` and refused beyond); `shapeplan.Controller` of a plan in the plane is
# the path follower, whose `step(t, q, v)` returns the two wheel torques;
# `system.urdf_efforts(tau)` gives each wheel joint its effort (the torque in the joint's own sign),
# applied here as a joint torque between body and wheel. The wheel rates in `v` are the measured
# ones (a slipping wheel stays visible); the controller's speeds come from the body's twist.

# %%
segway = shapeplan.load("segway")
path = shapeplan.plan(segway, shapeplan.paper_motion("circle"), motion="circle")
drive = segway.differential
scene = build_scene(segway, timestep=0.001)
model, data = scene.model, mujoco.MjData(scene.model)
free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
body, qa, va = model.jnt_bodyid[free], model.jnt_qposadr[free], model.jnt_dofadr[free]
wheels = {w.joint: (model.joint(w.joint).qposadr[0], model.joint(w.joint).dofadr[0]) for w in drive.wheels}
data.ctrl[:] = 0.0  # the loop applies its own torques

ctrl = shapeplan.Controller(segway, path, control_period=period)
ctrl.reset(t0=path.t[0])
ref = ctrl.reference(path.t[0])  # the plan's first state: axle midpoint, heading, pitch, speeds
start = segway.urdf_state(drive.configuration(*ref["p"], ref["psi"], ref["theta"]),
                          drive.joint_velocities(ref["psi"], [ref["s"], ref["omega"], ref["dtheta"]]))
R0 = start.root_pose[:3, :3]
data.qpos[qa : qa + 3] = start.root_pose[:3, 3]
mujoco.mju_mat2Quat(data.qpos[qa + 3 : qa + 7], R0.ravel())
data.qvel[va : va + 3], data.qvel[va + 3 : va + 6] = start.root_twist[:3], R0.T @ start.root_twist[3:]
for name, (qi, vi) in wheels.items():
    data.qpos[qi], data.qvel[vi] = start.positions[name], start.velocities[name]

t, trace = path.t[0], []
for k in range(int(3.0 / period)):  # three seconds of the circle
    mujoco.mj_forward(model, data)  # read
    R = data.xmat[body].reshape(3, 3)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, data.xpos[body]
    twist = np.concatenate([data.qvel[va : va + 3], R @ data.qvel[va + 3 : va + 6]])
    q_pin, v_pin = segway.state_from_urdf({n: data.qpos[qi] for n, (qi, _) in wheels.items()},
                                          {n: data.qvel[vi] for n, (_, vi) in wheels.items()},
                                          root_pose=pose, root_twist=twist)
    tau = ctrl.step(t, q_pin, v_pin)  # step: the two wheel torques
    data.qfrc_applied[:] = 0.0
    for name, effort in segway.urdf_efforts(tau).items():  # apply: a torque on each wheel joint
        data.qfrc_applied[wheels[name][1]] = effort
    trace.append((t, *q_pin[:2], *ctrl.reference(t)["p"]))  # plane_x, plane_y: the axle midpoint
    for _ in range(substeps):  # advance
        mujoco.mj_step(model, data)
    t += period
trace = np.array(trace)
miss = np.linalg.norm(trace[:, 1:3] - trace[:, 3:5], axis=1)
print(f"the segway on its circle in MuJoCo: largest distance from the planned axle midpoint {miss.max() * 1e3:.2f} mm")
assert miss.max() < 5e-3

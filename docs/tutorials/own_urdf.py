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
# Balancing robots are published for a simulator, not for a planner. A pybullet or Gazebo
# file makes the body the root, with six free degrees of freedom, and lets the floor hold it
# up by contact; it carries arms, meshes and plugins the balancing problem does not need; a
# Drake file puts everything in Drake's XML namespace and leaves out joint limits. shapeplan
# takes such files as they come, with at most the few words a user would add, and says what
# it assumed.
#
# This page plans for three robots written in those styles — a pybullet ballbot, a Gazebo
# two-wheeler with arms, a Drake cart-pole. The files were written for this page (they are
# not copies of anyone's robot) and live in `docs/tutorials/urdfs/` of the repository.
# Each section checks the robot, plans a motion and plays it back; every output below is
# what the library printed when the site was built. The last section is about the sidecar
# file, for what URDF cannot say.

# %%
import tempfile
import textwrap
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.cli import main
from shapeplan.model.output_form import output_linearization
from shapeplan.planning.planner import plan
from shapeplan.view.plots import plot_plan
from shapeplan.planning.trajectories import paper_motion
from shapeplan.view.visualize import write_html

URDFS = Path("urdfs")  # docs/tutorials/urdfs: the tutorials run in their own folder
playback = Path("../_playback/playback")  # copied into the site by the docs build (conf.py)
playback.mkdir(parents=True, exist_ok=True)


def failing(report):
    """The reasons of the properties that fail, one wrapped paragraph each."""
    for p in report.failing():
        print(textwrap.fill(f"({p.id}) {p.title}: {p.reason}", 96, subsequent_indent="    "))


def summary(p):
    print(f"{p.robot} {p.motion}: {'success' if p.success else 'FAILED'}, physical RMSE {p.rmse_m:.1e} m, "
          f"peak lean {np.degrees(p.max_shape_rad):.2f} deg, peak input {p.max_torque:.3g}")


# %% [markdown]
# ## A pybullet ballbot: the body is the root, the ball hangs on a spherical joint
#
# The file has no `world` link: its root `base_link` is the body, with mass. The ball hangs
# below it on a `spherical` joint — pybullet's extension, which urdfdom (and so Pinocchio)
# refuses — and touches the floor as a collision sphere. The body is drawn by a mesh beside
# the file.
#
# ```{literalinclude} urdfs/pybullet_ballbot.urdf
# :language: xml
# :start-at: <robot
# ```
#
# Loaded as it is, the robot stands on the floor: the loader finds the lowest collision
# geometry at the reference pose (the ball's sphere), re-roots the model there — ground
# coordinates of the ball centre, rolling without slip, the body's lean in two angles — and
# reports it. A joint without `<limit effort>` is passive unless named, so this robot has no
# motor yet, and the checker says what that breaks:

# %%
ballbot_urdf = URDFS / "pybullet_ballbot.urdf"
system = shapeplan.load(ballbot_urdf)
print("\n".join(system.model_info.lines()[:2]))  # root and ground contact
report = shapeplan.check(system)
print(report.table().splitlines()[-1])
failing(report)

# %% [markdown]
# The ball drive is the spherical joint's motor: name it (`--actuated ball_joint` on the
# command line), and it acts between ball and body about the two horizontal axes. Every
# property holds:

# %%
system = shapeplan.load(ballbot_urdf, actuated=["ball_joint"])
print("\n".join(system.model_info.lines()))
print(shapeplan.check(system).table())

# %% [markdown]
# It plans like a bundled robot. The paper's join-circle-leave motion (from rest onto a
# circle of radius 1 m, once around, and away), with the exact planner:

# %%
ballbot_plan = plan(system, paper_motion("join-circle-leave"), motion="join-circle-leave")
summary(ballbot_plan)
page = write_html(system, ballbot_plan, playback / "own_pybullet_ballbot.html")
print(f"wrote {page.name}: {page.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# In the playback the ball turns as rolling without slip turns it, about the horizontal
# axis perpendicular to its path — drag to orbit, scroll to zoom, "Open Controls" for the
# animation's time:
#
# <iframe id="playback-own-pybullet-ballbot" src="../playback/own_pybullet_ballbot.html"
#   title="pybullet ballbot playback" width="100%" height="420" style="border: 1px solid #ccc"></iframe>
#
# The same from the command line:
#
# ```bash
# shapeplan check urdfs/pybullet_ballbot.urdf --actuated ball_joint
# shapeplan plan urdfs/pybullet_ballbot.urdf join-circle-leave --actuated ball_joint --html ballbot.html
# ```

# %% [markdown]
# ## A Gazebo two-wheeler with arms: lock what is not balancing
#
# A ROS package: the URDF in `two_wheeler_description/urdf/`, its meshes (exported in
# millimetres, `scale="0.001 0.001 0.001"`) in `two_wheeler_description/meshes/`, referred
# to as `package://two_wheeler_description/meshes/...`. The body is the root again; two
# wheels on continuous joints with effort limits, their inertias written in a turned frame;
# two arms of two joints each; a ros_control `<transmission>` on every motor; `<gazebo>`
# blocks and a differential-drive plugin, which shapeplan ignores. One arm:
#
# ```{literalinclude} urdfs/two_wheeler_description/urdf/two_wheeler.urdf
# :language: xml
# :start-at: <!-- arms
# :end-before: <joint name="right_shoulder"
# ```
#
# Each wheel has its own motor, so once it balances on them alone the robot steers in the
# plane (a differential drive, {doc}`segway`). But the arms are four more shape variables with
# four motors, and the paper's class needs as many shape variables as inputs — property (ii)
# fails (checked, as for any robot, along the heading, the two wheels' motors as one input),
# and its reason names the joints that could be locked:

# %%
wheeler_urdf = URDFS / "two_wheeler_description" / "urdf" / "two_wheeler.urdf"
report = shapeplan.check(shapeplan.load(wheeler_urdf))
print(report.table().splitlines()[-1])
failing(report)

# %% [markdown]
# Arms are not part of the balancing problem: hold them still. `lock` takes fnmatch
# patterns on joint names and a value in rad or m (0 by default); on the command line
# `--lock PATTERN[=VALUE]`, in the sidecar a `[lock]` table. Here the shoulders are held at
# 0 (arms hanging) and the elbows at −1.2 rad, forearms forward — which moves the centre of
# mass ahead of the axle, so the upright equilibrium leans back a little. The locked arms'
# transmissions are dropped, each with a warning:

# %%
locks = {"*_shoulder": 0.0, "*_elbow": -1.2}
system = shapeplan.load(wheeler_urdf, lock=locks)
print("\n".join(system.model_info.lines()))
print(shapeplan.check(system).table())
lin = output_linearization(system)
upright = dict(zip(system.coordinates.independent, system.coordinates.r_eq))
print(f"upright at lean = {np.degrees(upright['lean']):.2f} deg; "
      f"lambda = {lin.rates.min():.3f} 1/s, K0 = {lin.K0[0, 0]:.4f} rad per m/s^2")

# %% [markdown]
# With the arms held, the wheels steer: the report's ground line says "differential drive",
# and the paper's line, (0, 0) → (2, 2) m, is driven in the plane, the heading along it. Its
# playback: the meshes are found through `package_dirs`
# (`--package-dir two_wheeler_description=DIR`, or a `ROS_PACKAGE_PATH` that holds the
# package); a mesh that cannot be found, or one whose path leads outside the URDF's folder
# and the package folders, is never read — it is drawn as its link's collision geometry,
# with a warning.

# %%
wheeler_plan = plan(system, paper_motion("line"), motion="line")
summary(wheeler_plan)
package = {"two_wheeler_description": URDFS / "two_wheeler_description"}
page = write_html(system, wheeler_plan, playback / "own_two_wheeler.html", package_dirs=package)
print(f"wrote {page.name}: {page.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-own-two-wheeler" src="../playback/own_two_wheeler.html"
#   title="two-wheeler playback" width="100%" height="420" style="border: 1px solid #ccc"></iframe>
#
# On the command line, `shapeplan check` prints the loader's warnings on stderr, then the
# same table, which ends with the verdict and the model's root, ground contact and locked
# joints:

# %%
import contextlib
import io

out, err = io.StringIO(), io.StringIO()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
    code = main(["check", str(wheeler_urdf), "--lock", "*_shoulder", "--lock", "*_elbow=-1.2"])
table = out.getvalue().splitlines()
print(err.getvalue().rstrip())
print("...")
print("\n".join(line for line in table[table.index("all properties hold"):] if not line.startswith("warning:")))
print("exit code", code)

# %% [markdown]
# and the plan with its playback is
#
# ```bash
# shapeplan plan urdfs/two_wheeler_description/urdf/two_wheeler.urdf line \
#     --lock '*_shoulder' --lock '*_elbow=-1.2' \
#     --package-dir two_wheeler_description=urdfs/two_wheeler_description --html two_wheeler.html
# ```

# %% [markdown]
# ## A Drake cart-pole: a namespace, and no limits
#
# Drake's examples write URDF in Drake's own default XML namespace, leave out `<limit>` on
# joints that have none (a rail, a free hinge) and declare actuators as `<transmission>`.
# Each of these is accepted with one warning that names the element and what was assumed:

# %%
cartpole_urdf = URDFS / "drake_cartpole.urdf"
system = shapeplan.load(cartpole_urdf)
print("\n".join(system.model_info.lines()))
print(shapeplan.check(system).table())

# %% [markdown]
# A 1.5 m move in 6 s, rest to rest (with the exact planner's pre- and post-actuation: the
# pole leans before the cart starts and after it stops), its figure and its playback:

# %%
cartpole_plan = plan(system, paper_motion("line", goal=(1.5, 0.0), duration=6.0), motion="1.5 m in 6 s")
summary(cartpole_plan)
print(f"plan grid {cartpole_plan.t[0]:.2f} .. {cartpole_plan.t[-1]:.2f} s")
fig = plot_plan(cartpole_plan, system)

# %%
page = write_html(system, cartpole_plan, playback / "own_drake_cartpole.html")
print(f"wrote {page.name}: {page.stat().st_size / 1e6:.1f} MB")

# %% [markdown]
# <iframe id="playback-own-drake-cartpole" src="../playback/own_drake_cartpole.html"
#   title="Drake cart-pole playback" width="100%" height="420" style="border: 1px solid #ccc"></iframe>
#
# ## What the loader accepts, and what it refuses
#
# With one warning line each: a free root (re-rooted at its ground contact: a collision
# sphere is a ball, a horizontal collision cylinder a wheel, coaxial wheels one wheel);
# `spherical` joints; a static root written as mass 0 (pybullet); `prismatic`/`revolute`
# without `<limit>`, `<limit>` without `effort`; a link of negligible mass with an invalid
# inertia (treated as massless); Drake's namespace. When the contact is a mesh, or the
# automatic choice is wrong, the sidecar's `[ground]` table says it (`link`, `radius`,
# `kind`). Everything that leaves the model ambiguous — a duplicate joint name, a missing
# parent, a loop, a free root with nothing to stand on — is an error (exit 2) that names the
# culprit. `shapeplan check --json` reports the same as the lines above, under `"model"`
# (`root`, `ground`, `locked`, `warnings`).

# %% [markdown]
# (sidecar)=
# ## The sidecar: what URDF cannot say
#
# Two things a balancing robot needs are outside URDF:
#
# - a motor whose torque acts **between two bodies** (ball and body, wheel and body) when
#   it is not on the joint between them: `<transmission>` names one joint per actuator;
# - a **rolling constraint** in a world-rooted model, which `<mimic>` cannot express
#   because of joint order or joint type — a continuous wheel (Pinocchio `nq = 2`)
#   following a prismatic base (`nq = 1`).
#
# Those go in an optional TOML file beside the URDF, named after it: `<stem>.shapeplan.toml`
# (`wheeled_pendulum.urdf` → `wheeled_pendulum.shapeplan.toml`). `shapeplan.load` picks it up
# by itself; `load(path, spec=...)` or `--spec FILE` names another. Its keys (see
# {mod}`shapeplan.model.spec`):
#
# | key | meaning |
# |---|---|
# | `output_link` | the link whose ground-plane position is the tracked output (optional) |
# | `[[coupling]]` `joint`, `follows`, `multiplier`, `offset` | `q[joint] = multiplier * q[follows] + offset`, as `<mimic>`; or `follows = { j1 = c1, j2 = c2 }` for several leaders |
# | `[[actuator]]` `name`, `joints` | an input whose torque does virtual work `τ Σ_j c_j dq_j`, with `joints = { name = c_j, ... }` |
# | `[lock]` | `"PATTERN" = value`: joints held still, as `lock=` and `--lock` |
# | `[ground]` | `link`, `radius` [m], `kind` (`"ball"` or `"wheel"`): the ground contact of a free root |
#
# The bundled wheeled pendulum's sidecar:
#
# ```{literalinclude} ../../robots/wheeled_pendulum/wheeled_pendulum.shapeplan.toml
# :language: toml
# ```
#
# Mistakes in a sidecar are errors that name the file, the line, the entry and the valid
# choices:

# %%
from shapeplan.model.robots import bundled_urdf

workdir = tempfile.TemporaryDirectory(prefix="shapeplan-docs-")  # removed when the kernel exits
bundled = bundled_urdf("wheeled_pendulum")  # robots/wheeled_pendulum/wheeled_pendulum.urdf
wheeled = Path(workdir.name) / bundled.name
wheeled.write_text(bundled.read_text())
sidecar_text = bundled.with_name("wheeled_pendulum.shapeplan.toml").read_text()
(Path(workdir.name) / "wheeled_pendulum.shapeplan.toml").write_text(
    sidecar_text.replace('follows = "base_x"', 'follows = "base"'))
try:
    shapeplan.load(wheeled)
except shapeplan.SpecError as error:
    print(f"{type(error).__name__}: {error}")

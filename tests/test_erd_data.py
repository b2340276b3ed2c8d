"""example-robot-data is a required dependency: its robots are found through the package, never skipped.

The suite's example-robot-data tests (every shipped URDF gets a verdict, named rejections, the
``erd:NAME`` targets) read the folder :func:`shapeplan.model.robots.erd_robots_dir` finds through the
installed distribution's own metadata, wherever pip put it. When it is missing, this test fails
and says so, instead of the others quietly collecting nothing.
"""

from __future__ import annotations

from shapeplan.model.robots import erd_robots, erd_urdf
from conftest import ERD_ROBOTS, ERD_URDFS


def test_example_robot_data_is_found_through_its_package():
    assert ERD_ROBOTS is not None and ERD_ROBOTS.is_dir(), \
        "example-robot-data (a required dependency) is not installed, or its robots folder moved"
    assert len(ERD_URDFS) >= 60  # 69 URDFs in example-robot-data 6.0.0
    assert len(erd_robots()) >= 60
    assert erd_urdf("solo12").is_file() and erd_urdf("solo12").is_relative_to(ERD_ROBOTS)

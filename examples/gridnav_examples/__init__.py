"""Example components for gridnav_bullet, one per kind a stack swaps most: a controller, a planner and a
localizer, each a frozen parameter dataclass, a class implementing the kind's protocol and a factory
``make_<name>(params, ctx)`` whose ``params`` attribute names the dataclass. The package's pyproject.toml
registers them in the entry-point groups ``gridnav_bullet.<kind>``:

- controller ``go_to_goal`` (:mod:`.go_to_goal`): a proportional go-to-point law, node after node;
- planner ``visibility`` (:mod:`.visibility`): a straight line where it fits, else the shortest free route
  pulled taut to its corners; raises the typed PlanningError subclasses;
- localizer ``scan_odometry`` (:mod:`.scan_odometry`): dead reckoning corrected by scan-to-map matching.

``pip install -e examples/``, then ``gridnav run scene1 --set controller.type=go_to_goal``. The page for
component authors is docs/plugins.md in the gridnav_bullet repository.
"""

#: the examples by kind: what the entry points register
COMPONENTS = {"controller": "go_to_goal", "planner": "visibility", "localizer": "scan_odometry"}

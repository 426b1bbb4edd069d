"""gridnav_bullet: navigation under considerable localization error, simulated in pybullet.

The layout follows the flow of a run (docs/architecture.md has the module table and the data flow):

- the kernel, flat in this folder: ``interfaces`` (the messages and protocols every component speaks),
  ``geometry``, ``grid``, ``clearance`` (the validity rule planners and controllers ask), ``errors``,
  ``params``, ``registry``, ``robot_params``, ``limits`` (resource bounds), ``paths`` and the ``cli``;
- the components, one package per role: ``localization/``, ``refine/``, ``planning/``, ``control/``;
- ``stack/``: the simulator-free Navigator, its recoveries, its safety layer and its working map;
- ``scene/``: presets, the scene schema and loader, scene references and the generators;
- ``sim/``: pybullet (world, robot, lidar), the scheduled events and faults;
- ``run/``: one run in the simulator (runner, episode, results) and the gymnasium environment;
- ``recording/``: the MCAP log (writer, reader, comparison) and the live Foxglove server;
- ``offline/``: the stack on a recorded log (replay, re-localization);
- ``experiments/``: sweeps; ``analysis/``: summaries, statistics, plots and animations;
- ``commands/``: the ``gridnav`` subcommands; ``testing/``: the pytest scenario matrix plugin.

The public entry points for scripts are :func:`gridnav_bullet.scene.load_scene`,
:func:`gridnav_bullet.run.runner.run` and :func:`gridnav_bullet.recording.read`.
"""

__version__ = "0.1.0"

"""gridnav_bullet: navigation under considerable localization error, simulated in pybullet.

The public entry points for scripts are :func:`gridnav_bullet.scene.load_scene`,
:func:`gridnav_bullet.runner.run` and :func:`gridnav_bullet.recording.read`.
"""

__version__ = "0.1.0"

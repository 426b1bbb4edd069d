"""Controllers (interfaces.Controller): ``tunnel`` (the paper's), ``robust_tunnel`` and ``pure_pursuit``.

``tunnel`` is the paper's twist-then-forward controller with held commands (:mod:`.tunnel`),
``robust_tunnel`` the same tunnel tracked in the odometry frame (:mod:`.robust_tunnel`), ``pure_pursuit``
the baseline (:mod:`.pure_pursuit`). Shared geometry
(heading error per eqs. 6-7, checkpoint circles, scan counts) is in :mod:`.common`. See docs/control.md."""

"""Controllers (interfaces.Controller): ``tunnel`` (the paper's twist-then-forward controller with held
commands, :mod:`.tunnel`) and ``pure_pursuit`` (the baseline, :mod:`.pure_pursuit`). Shared geometry
(heading error per eqs. 6-7, checkpoint circles, scan counts) is in :mod:`.common`. See docs/control.md."""

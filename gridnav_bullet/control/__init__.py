"""Controllers (interfaces.Controller): ``tunnel`` (the paper's twist-then-forward controller with held
commands, :mod:`.tunnel`), ``robust_tunnel`` (:mod:`.robust_tunnel`), ``pure_pursuit`` (the baseline,
:mod:`.pure_pursuit`) and ``dwa`` (move_base's dynamic window approach, :mod:`.dwa` with its kernels in
:mod:`.dwa_rollout` and :mod:`.dwa_field`). Shared geometry (heading error per eqs. 6-7, checkpoint
circles, scan counts) is in :mod:`.common`. See docs/control.md."""

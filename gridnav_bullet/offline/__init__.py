"""Tools that run the stack on a recorded log, without the simulator: the replay (:mod:`.replay`) and the
offline re-localization (:mod:`.relocalize`)."""

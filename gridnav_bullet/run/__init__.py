"""Runs in the simulator: one run from a scene (:func:`.runner.run`), the step-by-step :class:`.episode.Episode`
behind it and the gymnasium environment (:mod:`.env`), and what a run returns (:mod:`.results`)."""

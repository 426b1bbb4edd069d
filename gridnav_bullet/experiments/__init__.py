"""Experiments over many runs: sweep specs (:mod:`.spec`) and their parallel, resumable execution
(:mod:`.sweep`). Their statistics, tables and plots are in :mod:`gridnav_bullet.analysis`."""

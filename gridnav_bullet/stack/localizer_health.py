"""The localizer's health as the navigator reports it: the events a control step adds about the localizer
(``particles_injected`` after a scan when the localizer says it injected random particles,
``localizer_lost`` and ``localizer_recovered`` when its estimate's ``lost`` flag changes). The lost flag is
the condition the ``lost_drive`` and ``relocalize`` recoveries answer (:mod:`gridnav_bullet.stack.recovery`)."""

from __future__ import annotations

from typing import Any

from ..interfaces import Estimate, Event, Scan


class LocalizerHealth:
    """Watches one run's estimates (a fresh instance per run)."""

    def __init__(self) -> None:
        self.lost = False  # the last estimate reported was lost

    def events(self, localizer: Any, t: float, scan: Scan | None, est: Estimate) -> list[Event]:
        """This step's health events, at simulated time ``t`` (s), after the localizer's step."""
        events: list[Event] = []
        health = getattr(localizer, "health", None)
        if scan is not None and callable(health):
            h = health()
            if h.get("injected", 0):
                events.append(
                    Event(
                        t,
                        "particles_injected",
                        f"{h['injected']} random particles injected",
                        "debug",
                        {"injected": int(h["injected"]), "n_eff": float(h.get("n_eff", 0.0))},
                    )
                )
        if est.lost and not self.lost:
            events.append(
                Event(t, "localizer_lost", "the localizer reports it has lost the robot", "warning")
            )
            self.lost = True
        elif not est.lost and self.lost:
            events.append(Event(t, "localizer_recovered", "the localizer has found the robot again", "info"))
            self.lost = False
        return events

"""The navigation stack without a simulator: the :class:`~.navigator.Navigator` (localize, plan, follow, keep safe,
map and replan), its safety layer (:mod:`.safety`) and the robot's working map (:mod:`.map_update`)."""

"""Floor 4: the navigator's parts, each on its own.

- :mod:`~rcr_sumo.navigation.replan_schedule`: when to replan (the task changed, no path,
  newly seen ground contradicts the path, the period) and when to show the policy the plan;
- :mod:`~rcr_sumo.navigation.planner`: regions -> transition system -> product search ->
  grid path, with :mod:`~rcr_sumo.navigation.region_updates` (the regions regrown where the
  agent saw new ground) and :mod:`~rcr_sumo.navigation.standing_obstacles` (obstacles that
  stand on the path, stamped into its cost map);
- :mod:`~rcr_sumo.navigation.task_tracker`: the task and its Büchi run along the walk;
- :mod:`~rcr_sumo.navigation.crossing_guard`: the crossing guard asked about the path ahead
  (it keeps the path's samples between steps).

They use planning, regions and the world's interface only (not the relaxation stage, on the
same floor); :class:`rcr_sumo.navigator.Navigator` puts them together.
"""

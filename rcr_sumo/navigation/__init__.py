"""Floor 4: the navigator's parts, each on its own.

- :mod:`~rcr_sumo.navigation.replan_schedule`: when to replan (the task changed, no path,
  newly seen ground contradicts the path, the period) and when to show the policy the plan;
- :mod:`~rcr_sumo.navigation.region_updates`: the agent's regions, regrown where it saw new
  ground;
- :mod:`~rcr_sumo.navigation.task_tracker`: the task's Büchi states along the walk;
- :mod:`~rcr_sumo.navigation.standing_obstacles`: standing obstacles stamped into the path;
- :mod:`~rcr_sumo.navigation.crossing_guard`: the crossing guard asked about the path ahead.

They use planning, regions and the world's interface only; :class:`rcr_sumo.navigator.Navigator`
puts them together.
"""

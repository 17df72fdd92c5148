"""The SUMO bridge: the agent in live SUMO traffic, one module per area (as SUMO's own
``tools/traci`` has one per domain). The only package of rcr-sumo that imports libsumo
(and traci, its twin over a socket, for sumo-gui).

:class:`rcr_sumo.sim.sumo.world.SumoWorld` implements ``rcr_sumo.sim.interface.World`` as a
thin composition of the parts that talk to SUMO:

- ``simulation``: the SUMO process (start, step, close; one per process), its clocks, and
  the API every other part calls (libsumo; traci when the world is built with a GUI);
- ``gui``, ``gui_overlay``: sumo-gui started and connected; the shapes an episode draws;
- ``person``: the agent's person, moved onto lanes and crossings every step;
- ``vehicles``: the vehicles near the agent (a context subscription), as footprints;
- ``vehicle_routes``: where vehicles go (lanes ahead, red lights that hold them);
- ``lane_hold``: vehicles beside the agent on its road keep their lanes;
- ``traffic_lights``: which crossings are signalled, and where each light's program is.

and of modules that never call libsumo (testable without SUMO):

- ``config``: ``SumoConfig`` and the command line SUMO starts with;
- ``traffic``: background traffic files (randomTrips, or the user's own);
- ``home_net``: the net SUMO runs on, with the person's far-away home edge added;
- ``streets``, ``street_index``: road lanes and crossings as polygons, their cache, queries;
- ``placement``: which keepRoute mode a move takes and when the route goes home first;
- ``footprints``, ``vehicle_paths``: vehicles as boxes, their paths ahead as polylines;
- ``signal_phases``: a light's phases, how long it keeps a state, how long it stays red.

``benchmark`` holds the benchmark modes (traffic without the agent, a step-timing world).
Nothing is imported here, so that the pure modules load without libsumo.
"""

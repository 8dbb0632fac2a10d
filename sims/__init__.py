"""Layer 4: MuJoCo models and everything that runs them, in rooms ranked like the layers.

====================  ==========================================================================
``tooling``  (0)      reports, identification, plots, recordings, progress, processes, ports
``plants``   (1)      the MuJoCo arm and hexarotor, reference plants, sensors, surfaces
``rigs``     (2)      loops, tunings (every gain set and limit, once), hands, missions
``vehicle``  (3)      the PX4-like stand-in vehicle over MAVLink
``bridges``  (3)      physics for real PX4 / ArduPilot SITL
``servers``  (3)      networked plants over Zenoh and the remote laws
``scenarios`` (4)     leaves: the registered experiments; ``benchmarks`` (4) the timed hot paths;
                      ``viewer`` (4) a scenario's law live in MuJoCo's viewer
``cli``      (5)      the ``interact`` command
====================  ==========================================================================

A module imports only from rooms of lower rank (and its own room); the three rooms of rank 3 do
not import each other; nothing but the CLI imports a scenario. ``tests/sims/test_rooms.py`` enforces it.
"""

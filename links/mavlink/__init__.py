"""MAVLink 2 (pymavlink): the project dialect, the NED/FRD frame boundary, PX4 modes, an endpoint
and the offboard controller's client. Importing :mod:`links.mavlink.dialect` (which the endpoint
does) sets ``MAVLINK20=1`` before pymavlink is imported."""

"""Layer 3: transports and codecs that move the core's types. :mod:`links.mavlink` is MAVLink 2;
Zenoh comes in its own issue. Nothing here knows MuJoCo."""

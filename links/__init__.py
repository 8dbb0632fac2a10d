"""Layer 3: transports and codecs that move the core's types. :mod:`links.mavlink` is MAVLink 2;
:mod:`links.zenoh` is Zenoh. Nothing here knows MuJoCo."""

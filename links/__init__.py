"""Layer 3: transports and codecs that move the core's types (MAVLink, Zenoh).

Nothing here knows MuJoCo. The adapters are tracked in their own issues (MAVLink, Zenoh) and
land in this package; until then it holds no code.
"""

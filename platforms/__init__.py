"""Layer 2: how a platform realises a wrench — its task-space dynamics and actuation map.

``rigid_body`` gives the task-space dynamics of a free rigid body at a tool frame (the core's
rigid-body experiments, and the hexarotor's airframe); the arm and the hexarotor with its
allocation arrive in their own subpackages.
"""

"""The probe F/T link between the PX4 bridge and an offboard controller (``interact px4-bridge --ft-link``):
which MAVLink component sends what. Both sides are system 1, like the vehicle; TOOL_WRENCH (about the
probe tip, body FRD axes) from each, ODOMETRY (world NED, velocity body FRD) from the ground truth's."""

FT_MEASURED = 25  # MAV_COMP_ID_USER1: the realistic sensor's reading, what a controller may use
FT_TRUTH = 26  # MAV_COMP_ID_USER2: the ideal wrench and the true pose, for figures only

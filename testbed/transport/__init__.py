"""The wire between the world and the robots' onboard software (docs/hardware.md): the message
set of one control period with ROS 2 types, and the transports that carry it, in process or over
ROS 2 (DDS)."""

"""The robot and its drive: the mSRV-1's parameters and the desired-velocity -> wheel-speed
conversion (docs/design.md "The one rule of the layout")."""

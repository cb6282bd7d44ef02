"""Onboard software of the robots: what would run on the real vehicles.

Never imports ``testbed``, pybullet or cv2, and never sees ground truth
(docs/design.md, "The one rule of the layout").
"""

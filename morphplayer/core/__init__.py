"""numpy-only core: skeletons, motions, FK and the retarget/morph pipeline.

Never imports moderngl, glfw or imgui (DESIGN.md layers)."""
from .skeleton import Skeleton, SkeletonError
from .motion import Motion, MotionError, rest_motion
from .fk import fk, end_site_positions, world_matrices, motion_fk

__all__ = ["Skeleton", "SkeletonError", "Motion", "MotionError", "rest_motion",
           "fk", "end_site_positions", "world_matrices", "motion_fk"]

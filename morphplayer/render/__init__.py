"""moderngl rendering: GPU skinning, meta-mesh dissolve, skeletons, ground,
offscreen capture.  Imports core, never ui; GL objects live only here."""
from .camera import Camera, FollowCamera
from .frame import CharacterDraw, Frame, SkeletonDraw
from .renderer import CharacterHandle, Renderer, RenderSettings
from .target import RenderTarget

__all__ = ["Camera", "FollowCamera", "CharacterDraw", "Frame", "SkeletonDraw", "CharacterHandle", "Renderer",
           "RenderSettings", "RenderTarget"]

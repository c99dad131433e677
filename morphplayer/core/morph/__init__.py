"""The morph (paper 4): two clips blended on the meta-skeleton, frame by frame.

One job per module, in the order they build on each other:

- :mod:`.plan` -- when: the weight curves ``w(u)`` and the transition's
  timing (:class:`TransitionPlan`, with the optional time warp);
- :mod:`.layout` -- the meta tree renumbered breadth first, FK from local
  matrices (pointer jumping, or one level at a time);
- :mod:`.stretch` -- the skinning tables and the uniform shrink ``rho`` of
  the parts one side lacks;
- :mod:`.tables` -- what the rig builds once per settings (clip slerp
  tables, root rows, bone offsets, the meta-frame "sandwich", B's
  re-alignment) and the table rows of a clip time;
- the evaluation paths, which give the same numbers (tests compare them):
  :mod:`.reference` (readable, float64, the BVH export), :mod:`.small` (up
  to :attr:`MorphRig.SMALL` characters, float64, few numpy calls) and
  :mod:`.crowd` (more characters, float32, characters last);
- :mod:`.rig` -- :class:`MorphRig`, the three paths behind one
  :meth:`~MorphRig.evaluate`, and B's re-alignment onto A
  (:meth:`~MorphRig.realign`); :mod:`.output` its result :class:`RigOutput`.
"""
from .output import RigOutput
from .plan import CURVES, EASING_CURVES, TransitionPlan, weight, weight_slope
from .rig import MorphRig
from .tables import yaw_matrix

__all__ = ["CURVES", "EASING_CURVES", "MorphRig", "RigOutput", "TransitionPlan", "weight", "weight_slope",
           "yaw_matrix"]

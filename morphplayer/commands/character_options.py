"""The per-character options every command spells the same way (DESIGN.md):

``--units U[,U]``  the files' length unit: ``auto`` (default: detected from the
                   figure's size), ``m``, ``dm``, ``cm``, ``mm``, ``inch``,
                   ``cmu`` (CMU mocap units) or a number (metres per unit);
``--up AXIS[,AXIS]`` the files' up axis: ``auto`` (default: the floor plane of
                   the motion), ``Y`` or ``Z``;
``--align-pose P[,P]`` the pose alignment uses: ``rest``, ``auto`` (a frame of
                   the clip when the rest pose is degenerate) or a frame index
                   (default: the map's ``align_pose``, else ``rest``).

One value applies to every input; two comma-separated values apply to the
inputs in the order the command takes them (MOTION,TARGET; A,B;
SOURCE,TARGET).  Inputs are converted at load into Y up, metres; files are
written back in their own convention where the command says so.
"""
from __future__ import annotations

from ..errors import InputError

__all__ = ["add_options", "per_input", "check_align", "notes_clause", "placement_note"]


def add_options(p, inputs: str, align: bool = True) -> None:
    """Add ``--units``, ``--up`` (and ``--align-pose``) to parser ``p``;
    ``inputs`` names the inputs in order for the help (``"MOTION,TARGET"``)."""
    p.add_argument("--units", default="auto", metavar="U[,U]",
                   help=f"length unit of {inputs}: auto (detected), m, dm, cm, mm, inch, cmu or metres per "
                        f"unit; one value for all or one per input (default auto)")
    p.add_argument("--up", default="auto", metavar="AXIS[,AXIS]",
                   help=f"up axis of {inputs}: auto (floor of the motion), Y or Z (default auto)")
    if align:
        p.add_argument("--align-pose", default=None, metavar="P[,P]",
                       help=f"pose {inputs} align on: rest, auto (a representative frame when the rest pose "
                            f"is degenerate) or a frame index (default: the map's, else rest)")


def per_input(value, n: int, flag: str) -> list:
    """``"cm"`` -> ``["cm"] * n``; ``"cm,auto"`` -> ``["cm", "auto"]`` (n == 2);
    None -> ``[None] * n``.  Other counts are an InputError naming the flag."""
    if value is None:
        return [None] * n
    parts = [v.strip() for v in str(value).split(",")]
    if len(parts) == 1:
        return parts * n
    if len(parts) != n or not all(parts):
        raise InputError(flag, f"give one value for all inputs or {n} comma-separated values, not {value!r}")
    return parts


def check_align(values: list, flag: str = "--align-pose") -> list:
    from ..core.pose_choice import parse_align_pose
    out = []
    for v in values:
        if v is None:
            out.append(None)
            continue
        try:
            out.append(parse_align_pose(v))
        except ValueError as e:
            raise InputError(flag, str(e)) from None
    return out


def notes_clause(notes) -> str:
    """The conversions and alignment poses chosen, as a clause for the
    command's one summary line on stderr (``""`` when there are none):
    a command says what it chose, and bad input still gets one line only."""
    return f" [{'; '.join(notes)}]" if notes else ""


def placement_note(label: str, spec, placement) -> str | None:
    """A clause for a conversion that happened (None for a file taken as it is)."""
    if placement is None or placement.identity:
        return None
    from ..io.load import split_spec
    return f"{label} {split_spec(spec)[0].name} in {placement.short()}"

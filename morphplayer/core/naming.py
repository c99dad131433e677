"""Joint-name normalisation for automatic bone correspondence.

A joint name says three things that matter for matching: a *side* (left,
right, none), an anatomical *concept* (thigh, shin, hand, spine...) and
decoration (namespaces like ``mixamorig:``, rig prefixes like ``b_`` or
``Bip01``, serial numbers like Fox's ``_015``, chain numbering like
``spine_02``).  :func:`parse_names` strips the decoration *per skeleton*
(a prefix or serial suffix is recognised because most names of that skeleton
carry it, not from a list of rigs) and returns one :class:`JointName` each;
:func:`name_similarity` compares two of them.

Numbers inside a chain (``Spine1``/``spine_02``) are deliberately ignored by
the similarity: rigs disagree on where numbering starts (Mixamo's ``Spine1``
is CMU's ``Spine``), so chain order is left to topology and geometry.

The vocabulary is generic anatomy (hip/upleg/thigh, knee/leg/shin/calf, ...),
not tables of particular rigs.  numpy-free, pure Python.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["JointName", "tokenize", "parse_names", "name_similarity", "CONCEPTS"]

# Side words, recognised only as the first or last token of a name (so an "l"
# inside a word list is not a side).  +1 left, -1 right.
_SIDE = {"left": 1, "l": 1, "lf": 1, "lft": 1, "lt": 1,
         "right": -1, "r": -1, "rt": -1, "rgt": -1, "ri": -1}

# Concept -> words / compact phrases meaning it.  A phrase is the joint's words
# glued together ("up leg" -> "upleg"); single words are looked up last.
CONCEPTS = {
    "pelvis": ["hips", "pelvis", "hip", "cog", "com", "centerofmass", "waist", "hipcenter", "hipscenter", "becken"],
    "root": ["root", "rootjoint", "reference", "base", "world", "armature", "master"],
    "spine": ["spine", "chest", "upperchest", "back", "lowerback", "upperback", "torso", "abdomen",
              "belly", "thorax", "ribcage", "ribs", "lumbar", "thoracic", "vertebra", "trunk", "body"],
    "neck": ["neck", "cervical"],
    "head": ["head", "skull", "cranium"],
    "clavicle": ["clavicle", "collar", "collarbone", "shoulder", "scapula", "shoulderblade"],
    "upperarm": ["upperarm", "uparm", "arm", "humerus", "biceps"],
    "forearm": ["forearm", "lowerarm", "loarm", "elbow", "radius", "ulna"],
    "hand": ["hand", "wrist", "palm", "carpal", "metacarpal", "paw", "manus"],
    "thigh": ["thigh", "upleg", "upperleg", "femur", "hipjoint"],
    "shin": ["shin", "calf", "knee", "leg", "lowerleg", "loleg", "tibia", "crus", "shank"],
    "foot": ["foot", "feet", "ankle", "tarsal", "heel", "pes", "hoof"],
    "toe": ["toe", "toes", "toebase", "ball", "phalanx"],
    "finger": ["finger", "fingers", "fingerbase", "digit"],
    # Which finger: same family as "finger", told apart from each other.
    "finger.index": ["index", "handindex", "pointer", "forefinger"],
    "finger.middle": ["middle", "handmiddle", "mid"],
    "finger.ring": ["ring", "handring"],
    "finger.pinky": ["pinky", "pinkie", "little", "handpinky", "handlittle"],
    "thumb": ["thumb", "handthumb", "pollex"],
    "tail": ["tail", "caudal"],
    "face": ["jaw", "eye", "eyes", "eyelid", "brow", "lip", "lips", "mouth", "nose", "ear", "ears",
             "tongue", "teeth", "cheek", "chin", "eyebrow"],
}
_WORD2CONCEPT = {w: c for c, ws in CONCEPTS.items() for w in ws}

# Concepts that are close enough to count as weak agreement.
_RELATED = {frozenset(p) for p in [("pelvis", "root"), ("finger", "thumb"), ("foot", "toe"),
                                   ("spine", "pelvis"), ("neck", "head"), ("spine", "neck"),
                                   ("hand", "finger"), ("hand", "thumb")]}

# Words marking helper / leaf-marker joints: never the anatomical bone itself.
_HELPER = {"twist", "roll", "ik", "fk", "pole", "target", "helper", "aux", "ctrl", "ctl", "mch",
           "control", "socket", "attach", "prop", "weapon", "gun", "nub", "end", "tip", "top",
           "null", "dummy", "share", "corrective", "driver", "effector"}
_END = {"end", "nub", "tip", "top", "endsite"}


@dataclass(frozen=True)
class JointName:
    """A parsed joint name.

    ``side`` +1 left / -1 right / 0 none; ``words`` the meaningful lower-case
    words (no side, numbers, prefixes); ``compact`` them glued; ``concept`` a
    key of :data:`CONCEPTS` or None; ``helper`` true for twist/IK/end-marker
    joints; ``end`` true for leaf markers (``HeadTop_End``, ``Toe0Nub``);
    ``numbers`` the numbers in the name (``Spine1`` -> ``(1,)``).
    """
    raw: str
    side: int
    words: tuple
    compact: str
    concept: str | None
    helper: bool
    end: bool
    numbers: tuple = ()


# Word boundaries inside a name: camelCase, an acronym before a word
# ("IKTarget"), letters to digits and back.  One pass of zero-width matches
# replaced by a plain space: the same string the four substitutions
# ``([a-z])([A-Z])``, ``([A-Z]+)([A-Z][a-z])``, ``([A-Za-z])([0-9])``,
# ``([0-9])([A-Za-z])`` -> ``\1 \2`` gave one after another (tested on
# random names), ~4x faster (their group templates were most of a first
# sight's name parsing).
_CAMEL = re.compile(r"(?<=[a-z])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])|(?<=[A-Za-z])(?=[0-9])|(?<=[0-9])(?=[A-Za-z])")
_SPLIT = re.compile(r"[^A-Za-z0-9]+")
_NAMESPACE = re.compile(r"[:|]")
_FILLER = frozenset(("joint", "jnt", "bone", "bn", "def", "org", "drv"))


def tokenize(name: str) -> list:
    """Lower-case tokens: namespaces dropped, split at separators, camelCase, digits.

    ``"mixamorig:LeftUpLeg"`` -> ``["left", "up", "leg"]``;
    ``"LHipJoint"`` -> ``["l", "hip", "joint"]``; ``"b_Spine01_02"`` ->
    ``["b", "spine", "01", "02"]``; ``"thigh.L"`` -> ``["thigh", "l"]``.
    """
    s = (_NAMESPACE.split(name)[-1] or name) if ":" in name or "|" in name else name  # Maya/FBX namespaces, DAG paths
    s = _CAMEL.sub(" ", s)
    toks = [t.lower() for t in _SPLIT.split(s) if t]
    out = []
    for t in toks:  # "leftarm" written without camel case
        if not (t.startswith("left") or t.startswith("right")):
            out.append(t)  # (the common case, without the loop below)
            continue
        for sw in ("left", "right"):
            if t.startswith(sw) and len(t) > len(sw) + 2 and t[len(sw):].isalpha():
                out.extend([sw, t[len(sw):]])
                break
        else:
            out.append(t)
    return out


def _strip_common_prefix(toks_list):
    """Drop leading tokens that most names of the skeleton share (``b_``, ``Bip01``)."""
    n = len(toks_list)
    while True:
        firsts = [t[0] for t in toks_list if len(t) > 1]
        if not firsts or n < 3:
            return toks_list
        best = max(set(firsts), key=firsts.count)
        if (firsts.count(best) < 0.6 * n or best in _SIDE or best in _WORD2CONCEPT):
            return toks_list
        toks_list = [t[1:] if len(t) > 1 and t[0] == best else t for t in toks_list]
        # "Bip01" splits into "bip", "01": the number goes with the prefix.
        firsts = [t[0] for t in toks_list if len(t) > 1]
        if firsts and all(f.isdigit() for f in firsts) and len(firsts) >= 0.6 * n and len(set(firsts)) == 1:
            toks_list = [t[1:] if len(t) > 1 and t[0] == firsts[0] else t for t in toks_list]


def _strip_serial_suffix(toks_list):
    """Drop a trailing serial number that (nearly) every name has, all distinct (Fox's ``_015``)."""
    n = len(toks_list)
    last = [t[-1] if t and t[-1].isdigit() and len(t) > 1 else None for t in toks_list]
    nums = [x for x in last if x is not None]
    if n >= 4 and len(nums) >= 0.8 * n and len(set(int(x) for x in nums)) == len(nums):
        return [t[:-1] if x is not None else t for t, x in zip(toks_list, last)]
    return toks_list


def _concept(words) -> str | None:
    compact = "".join(words)
    if compact in _WORD2CONCEPT:
        return _WORD2CONCEPT[compact]
    # Adjacent pairs ("up leg", "lower arm", "toe base") before single words.
    for i in range(len(words) - 2, -1, -1):
        pair = words[i] + words[i + 1]
        if pair in _WORD2CONCEPT:
            return _WORD2CONCEPT[pair]
    # English compounds put the head noun last: "hand index" is a finger.
    for w in reversed(words):
        if w in _WORD2CONCEPT:
            return _WORD2CONCEPT[w]
    return None


def parse_names(names) -> list:
    """:class:`JointName` for every name of one skeleton (decoration detected jointly)."""
    toks_list = _strip_serial_suffix(_strip_common_prefix([tokenize(n) for n in names]))
    out = []
    for raw, toks in zip(names, toks_list):
        toks = list(toks)
        side = 0
        if len(toks) > 1 and toks[0] in _SIDE:
            side = _SIDE[toks.pop(0)]
        elif len(toks) > 1 and toks[-1] in _SIDE:
            side = _SIDE[toks.pop()]
        elif len(toks) > 1 and toks[-1].isdigit() and len(toks) > 2 and toks[-2] in _SIDE:
            side = _SIDE[toks.pop(-2)]
        if side == 0:  # "LHipJoint" -> ["l", "hip", "joint"] handled above; "Hand_L_01" too
            for i, t in enumerate(toks[1:-1], 1):
                if t in ("left", "right"):
                    side = _SIDE[toks.pop(i)]
                    break
        # (List comprehensions and set tests: the generators' set-up was most
        # of a first sight's name parsing; the same tuples and flags.)
        words = tuple([t for t in toks if not t.isdigit() and t not in _FILLER])
        helper = not _HELPER.isdisjoint(words)
        end = not _END.isdisjoint(words)
        core = tuple([w for w in words if w not in _HELPER]) if helper else words
        core = core or words
        numbers = tuple([int(t) for t in toks if t.isdigit()])
        concept = _concept(core)
        if concept == "pelvis" and side and core == ("hip",):
            concept = "thigh"  # "HipLeft", "L_Hip": the hip *joint*, where the thigh starts
        out.append(_joint_name(str(raw), side, words, "".join(words), concept, helper, end, numbers))
    return out


def _joint_name(raw, side, words, compact, concept, helper, end, numbers) -> JointName:
    """``JointName(...)``, the same object, without the frozen dataclass's
    eight ``object.__setattr__`` calls (~4 us a name: a third of a first
    sight's name parsing).  tests/core/test_first_sight_exact.py checks that
    it equals the constructor's, field for field."""
    jn = object.__new__(JointName)
    jn.__dict__.update(raw=raw, side=side, words=words, compact=compact, concept=concept, helper=helper,
                       end=end, numbers=numbers)
    return jn


def name_similarity(a: JointName, b: JointName) -> float | None:
    """Agreement of two parsed names in ``[-1, 1]``, or None when names say nothing.

    1 for the same words and numbers, 0.9 for the same words, 0.8 for the same concept, 0.3 for
    related concepts, -0.6 for different known concepts, and -1 when only
    one is a helper (twist/IK/end marker: never the bone itself).  Sides are compared elsewhere
    (from geometry, with names fixing which side is left).
    """
    if not a.words or not b.words:
        return None
    if a.helper != b.helper:
        return -1.0
    if a.compact == b.compact:
        # Chain numbering only breaks ties (rigs start counting differently).
        return 1.0 if a.numbers == b.numbers else 0.9
    if a.concept and b.concept:
        if a.concept == b.concept:
            return 0.8
        fa, fb = a.concept.split(".")[0], b.concept.split(".")[0]
        if fa == fb:  # "finger" vs "finger.index": related; index vs ring: not
            return 0.3 if "." not in a.concept or "." not in b.concept else -0.6
        if frozenset((fa, fb)) in _RELATED:
            return 0.3
        return -0.6
    common = set(a.words) & set(b.words)
    if common:
        return 0.6 * len(common) / len(set(a.words) | set(b.words))
    return None

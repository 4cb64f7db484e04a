"""Warnings: creatures that check but cannot do what their actuators promise,
and controllers' lets that no tree uses.

:func:`warnings` runs after :func:`gpdsl.types.check` (``gpdsl check`` prints
what it finds as ``FILE:LINE:COL: warning: MESSAGE``). A warning is only given
when it is *provable*, from the source alone, in the ideal rigid-body model the
world approximates (rigid bones, exact pivots, a rigid flat floor); no warning
depends on a tolerance, a time step or a guess. Each rule below says why.

What a spring can do
--------------------

A spring only ever acts through its length ``L``: its force is
``k (L - rest) + c dL/dt`` along the line between its anchors, and it does work
only when ``L`` changes. So

* **A spring with both anchors on one bone** has a constant ``L``: it can never
  change anything. (The type checker already rejects it; the rule is here for
  modules that did not go through :func:`~gpdsl.types.check`.)
* **A spring anchored at the pivot of a joint between its two bones** (one
  anchor *is* the joint's point, say ``head.end`` for ``joint neck head.end
  body.start``) has ``L`` = the distance from the pivot to its other anchor,
  fixed by the rigidity of that other bone: again it can never change anything.
  With both anchors at the pivot its ends never part at all.

Straight spans (the issue's inchworm)
-------------------------------------

A spring from ``P`` on bone ``A`` to ``Q`` on bone ``B``, where ``A`` and ``B``
are linked by joints whose pivots lie on the straight segment from ``P`` to
``Q``: by the triangle inequality ``L <= |P O1| + |O1 O2| + ... + |Ok Q|``,
with equality exactly in the drawn, straight pose, so ``L`` is at its maximum
there and its derivative with respect to every joint angle is zero (all the
cross products ``(Q - P) x (Oi - P)`` vanish). The spring then exerts no
generalised force on any joint, whatever its state, stiffness or damping: its
pull and push pass through the pivots, and the bones only carry it as tension or
compression. That is *all* that can be proved about the spring on its own: it
cannot **start** a bend. Once something else has bent a joint it acts (a
contracting spring folds the bend further), so it is useless only when nothing
else can bend the joints first. Two things could:

1. **another actuator**: an angular spring or motor anywhere in the spring's
   jointed body, or another spring that could move part of it (even a spring to a
   separate body: it can slide or turn its bones);
2. **gravity and the floor**: a straight chain drawn tilted falls on one end and
   folds on impact (measured: 29 degrees with the springs relaxed, then 92 once
   a spring contracts), bones of unequal thickness land one before the other and
   the thin ones droop, and a joint whose ``limit`` excludes its drawn angle
   snaps into range at the start.

So the rule is: a **jointed body that lies flat**, every bone on one horizontal
line ``y = h`` (exactly: the same numbers in the source), all with the same
``radius`` as written, every joint free to stay at its drawn angle (no
``limit``, or ``low <= 0 <= high``), with no angular spring, no motor and no
spring to another body, and no spring of zero drawn length. Such a body can
move as one rigid rod: uniform gravity lets it fall without internal forces, it
lands along its whole length at once, it rests with the floor pushing each bone
straight up, claws pin points of that line, and every spring force lies along
the line (through every pivot) and is carried by the joints as tension or
compression. Every law of the model is satisfied with no joint turning and no
spring changing length, so no controller can make it do anything else. (On the
floor under downward gravity the rest is also stable: lifting a joint by a
small angle costs weight times a lever arm, while a contracting spring gains
only in proportion to that angle.) Every spring of such a body gets a warning;
the inchworm's two do.

Not warned, because not provable: a straight span in any other pose (tilted,
standing up, over unequal bones), anything across an angular spring or motor
(those always act on their joint), and a claw that may never reach the floor.

pymunk is close to, not equal to, that model: its contacts are soft (a bone
sinks a fraction of a centimetre into the floor on landing, unequal masses sink
unequally) and a claw that grips during the landing pins its point a little
low. A bend that noise starts, a contracting spring then adds to, within the
same order. Measured on the inchworm: pumping its springs bends its joints by
3e-9 degrees in ten seconds, claws gripping on landing by 0.15 to 0.7 degrees
and 0.2 cm; evolution moved it 0.066 cm in 15 generations. Over 384 random flat
bodies (``gpdsl.strategies.creatures()`` flattened, claws removed), landing
bent short bones by up to 0.66 degrees with the springs idle, and pumping the
springs changed a joint angle by at most 0.52 degrees and the distance by at
most 0.035 cm. Solver noise is not a gait: a spring that can bend a joint
moves it by tens of degrees.

The creature as a whole
-----------------------

* A creature with no active component at all: every controller plays it the
  same way (there is nothing to control).
* A creature with no spring, angular spring or motor, each of whose jointed
  bodies lies flat as above (claws allowed): nothing can bend it, so no
  controller can make it move. (With springs, the spring warnings say it.)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from gpdsl.errors import DslTypeError, DslWarning, Pos
from gpdsl.syntax import ast as A
from gpdsl.types import check_creature, point_xy

__all__ = ["warnings", "creature_warnings", "controller_warnings"]

_XY = tuple[float, float]


def _quoted(names: Iterable[str]) -> str:
    """``'a'``, ``'a' and 'b'``, ``'a', 'b' and 'c'``."""
    q = [f"'{n}'" for n in names]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " and " + q[-1]


class _Body:
    """The jointed bodies (connected components of bones under joints) of a
    creature that passed the type checker."""

    def __init__(self, c: A.Creature) -> None:
        self.bones = {b.name: b for b in c.parts(A.Bone)}
        self.joints = c.parts(A.Joint)
        # bone -> [(joint, other bone)], in declaration order (a deterministic BFS)
        self.links: dict[str, list[tuple[A.Joint, str]]] = {n: [] for n in self.bones}
        for j in self.joints:
            self.links[j.a.bone].append((j, j.b.bone))
            self.links[j.b.bone].append((j, j.a.bone))
        self.component: dict[str, int] = {}
        self.count = 0
        for name in self.bones:
            if name in self.component:
                continue
            mark = self.count
            self.count += 1
            todo = [name]
            self.component[name] = mark
            while todo:
                for _, other in self.links[todo.pop()]:
                    if other not in self.component:
                        self.component[other] = mark
                        todo.append(other)

    def members(self, comp: int) -> list[A.Bone]:
        return [b for n, b in self.bones.items() if self.component[n] == comp]

    def path(self, a: str, b: str) -> list[A.Joint]:
        """The joints of a shortest path from bone ``a`` to bone ``b`` (same body)."""
        back: dict[str, tuple[A.Joint, str] | None] = {a: None}
        queue = deque([a])
        while queue:
            here = queue.popleft()
            if here == b:
                break
            for j, other in self.links[here]:
                if other not in back:
                    back[other] = (j, here)
                    queue.append(other)
        out: list[A.Joint] = []
        step = back.get(b)
        while step is not None:
            out.append(step[0])
            step = back[step[1]]
        return out[::-1]


def _at_pivot(s: A.Spring, j: A.Joint) -> bool:
    """True if joint ``j`` links the spring's two bones and one of the spring's
    anchors is the very point the joint pins (the same bone and the same point)."""
    if {j.a.bone, j.b.bone} != {s.a.bone, s.b.bone}:
        return False
    pins = {(j.a.bone, j.a.where), (j.b.bone, j.b.where)}
    return (s.a.bone, s.a.where) in pins or (s.b.bone, s.b.where) in pins


def _pivot_message(s: A.Spring, j: A.Joint) -> str:
    pins = {(j.a.bone, j.a.where), (j.b.bone, j.b.where)}
    a_in, b_in = (s.a.bone, s.a.where) in pins, (s.b.bone, s.b.where) in pins
    if a_in and b_in:
        return (f"spring '{s.name}' joins the two sides of the joint '{j.name}': its ends "
                "never move apart, so it cannot bend any joint")
    other = s.b.bone if a_in else s.a.bone
    return (f"spring '{s.name}' is anchored at the pivot of the joint '{j.name}', so its "
            f"length is fixed by the bone '{other}': it cannot bend any joint")


def _flat(body: _Body, comp: int, springs: list[A.Spring], turned: set[str]) -> bool:
    """True if jointed body ``comp`` provably keeps its drawn shape (module notes)."""
    bones = body.members(comp)
    h = bones[0].start[1]
    if any(b.start[1] != h or b.end[1] != h for b in bones):
        return False  # not flat: gravity and the floor can bend it
    if len({b.radius for b in bones}) != 1:
        return False  # a thicker bone lands first and the others droop
    names = {b.name for b in bones}
    for j in body.joints:
        if j.a.bone not in names:
            continue
        if j.name in turned:
            return False  # an angular spring or motor bends it
        if j.limit is not None and not (j.limit[0] <= 0.0 <= j.limit[1]):
            return False  # the joint snaps into its range at the start
    for s in springs:
        inside = (s.a.bone in names, s.b.bone in names)
        if inside == (True, True):
            pa = point_xy(body.bones[s.a.bone], s.a.where)
            pb = point_xy(body.bones[s.b.bone], s.b.where)
            if pa == pb:
                return False  # no direction in the drawn pose: not provable
        elif any(inside):
            return False  # a spring to another body can slide or turn this one
    return True


def _span_message(c: A.Creature, body: _Body, s: A.Spring) -> str:
    path = body.path(s.a.bone, s.b.bone)
    # Every point lies on y = h: the span is straight when the anchors and the
    # pivots come in order along x (or all in the opposite order).
    xs = [point_xy(body.bones[s.a.bone], s.a.where)[0]]
    xs += [point_xy(body.bones[j.a.bone], j.a.where)[0] for j in path]
    xs.append(point_xy(body.bones[s.b.bone], s.b.where)[0])
    steps = [b - a for a, b in zip(xs, xs[1:])]
    ordered = all(d >= 0 for d in steps) or all(d <= 0 for d in steps)
    joints = _quoted(j.name for j in path)
    noun = "joint" if len(path) == 1 else "joints"
    pivots = "the pivot" if len(path) == 1 else "their pivots"
    if ordered:
        head = f"spring '{s.name}' spans the {noun} {joints} in a straight line"
    else:
        head = f"spring '{s.name}' lies folded along the straight line of the {noun} {joints}"
    return (f"{head}: its force passes through {pivots}, so it cannot bend any joint "
            f"(creature '{c.name}' lies flat, with no angular spring or motor to bend "
            "one first)")


def _rules(c: A.Creature) -> list[tuple[Pos | None, str]]:
    """(position, message) of every warning of creature ``c``, in source order."""
    bone_names = {b.name for b in c.parts(A.Bone)}
    springs = list(c.parts(A.Spring))
    found: dict[str, str] = {}  # spring name -> message

    for s in springs:
        if s.a.bone == s.b.bone and s.a.bone in bone_names:
            found[s.name] = (f"spring '{s.name}' joins two points of the bone '{s.a.bone}': "
                             "it cannot bend any joint")
    try:
        check_creature(c)
    except DslTypeError:
        # Ill-typed: the checker reports it; only the one-bone rule needs no
        # geometry, so nothing else is claimed about a body that cannot be built.
        return [(s.pos, found[s.name]) for s in springs if s.name in found]

    body = _Body(c)
    for s in springs:
        for j in body.joints:
            if _at_pivot(s, j):
                found[s.name] = _pivot_message(s, j)
                break

    # Joints an angular spring or motor turns: those always act on their joint.
    turners: tuple[A.AngularSpring | A.Motor, ...] = (*c.parts(A.AngularSpring),
                                                      *c.parts(A.Motor))
    turned = {p.joint for p in turners}
    live = [s for s in springs if s.name not in found]
    flat_comps = {comp for comp in range(body.count)
                  if _flat(body, comp, live, turned)}
    for s in live:
        if body.component[s.a.bone] in flat_comps:
            found[s.name] = _span_message(c, body, s)

    out: list[tuple[Pos | None, str]] = []
    if not c.active:
        out.append((c.pos, f"creature '{c.name}' has no spring, claw, angular spring or "
                           "motor: every controller plays it the same way"))
    elif not springs and not turned and len(flat_comps) == body.count:
        out.append((c.pos, f"creature '{c.name}' lies flat and has no spring, angular "
                           "spring or motor: nothing can bend it, so no controller can "
                           "make it move"))
    out += [(s.pos, found[s.name]) for s in springs if s.name in found]
    return out


def creature_warnings(creature: A.Creature, filename: str = "<string>",
                      text: str | None = None) -> list[DslWarning]:
    """The warnings of one creature, located in ``text`` (the source of
    ``filename``) when its parts carry positions."""
    return [DslWarning.at(msg, pos, filename, text) for pos, msg in _rules(creature)]


def controller_warnings(ctl: A.Controller, filename: str = "<string>",
                        text: str | None = None) -> list[DslWarning]:
    """A let no tree needs (directly or through other lets): computed for
    nothing, and most likely a tree that was meant to use it does not."""
    needed = {lt.name for lt in A.needed_lets(ctl.lets, [a.expr for a in ctl.assigns])}
    stmts: tuple[A.Let | A.Assign, ...] = (*ctl.lets, *ctl.assigns)
    used = {r.name for st in stmts for r in A.refs(st.expr)}
    out = []
    for lt in ctl.lets:
        if lt.name in needed:
            continue
        why = ("is used only by lets that no tree uses" if lt.name in used
               else "is never used")
        out.append(DslWarning.at(f"let '{lt.name}' {why}", lt.pos, filename, text))
    return out


def warnings(module: A.Module) -> list[DslWarning]:
    """Every warning of ``module``, in source order; never raises.

    Meant for a module that passed :func:`gpdsl.types.check`; on one that did
    not, creatures that fail the checker get only the warnings that need no
    geometry (the checker's errors say the rest).
    """
    out: list[DslWarning] = []
    for d in module.decls:
        if isinstance(d, A.Creature):
            out += creature_warnings(d, module.filename, module.source)
        elif isinstance(d, A.Controller):
            out += controller_warnings(d, module.filename, module.source)
    return out

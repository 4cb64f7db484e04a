"""The type checker: strict, as the seed chapter asks.

Checks arity and Bool/Num types of every expression node, resolves every name
against its creature (a joint where a bone is needed is an error), rejects
duplicate names and bodies that cannot be built, and gives every active
component exactly one tree of its root type:

* a claw (two states) takes a ``Bool`` tree: ``true`` grips, ``false`` releases;
* a spring, angular spring or motor (three states) takes a ``Num`` tree: below
  -1 picks the first state, above +1 the third, otherwise the middle one.

:func:`check` collects every error of a module and raises the first as a
:class:`~gpdsl.errors.DslTypeError` whose ``errors`` lists them all.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from gpdsl.errors import DslError, DslTypeError, Pos
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type

__all__ = ["check", "check_creature", "check_controller", "check_expr", "point_xy",
           "root_type", "JOINT_TOLERANCE"]

#: Two bone points closer than this (in world units, cm) coincide for a joint.
JOINT_TOLERANCE = 1e-6

_AZIMUTH = ("azimuth needs a 3D world, and gpdsl worlds are 2D; use elevation(bone) "
            "or angle(joint) instead")


def root_type(part: A.ActivePart) -> Type:
    """The type of the tree an active component takes."""
    return Type.BOOL if isinstance(part, A.Claw) else Type.NUM


class _Errors:
    def __init__(self, module: A.Module | None) -> None:
        self.filename = module.filename if module else "<string>"
        self.text = module.source if module else None
        self.found: list[DslError] = []

    def add(self, message: str, *where: Pos | None) -> None:
        pos = next((p for p in where if p is not None), None)
        self.found.append(DslTypeError.at(message, pos, self.filename, self.text))

    def raise_if_any(self) -> None:
        if self.found:
            # In file order, as a reader goes through the file (the checker
            # visits creatures before the controllers that use them).
            found = sorted(self.found, key=lambda e: (e.line, e.column))
            found[0].others = found[1:]
            raise found[0]


def _unknown(name: str, candidates: Iterable[str]) -> str:
    """``unknown name 'x'``, with the closest name of the kind wanted, if any."""
    close = difflib.get_close_matches(name, list(candidates), n=1)
    return f"unknown name '{name}'" + (f"; did you mean '{close[0]}'?" if close else "")


def _kind_name(part: object) -> str:
    return {
        A.Bone: "bone", A.Joint: "joint", A.Spring: "spring", A.Claw: "claw",
        A.AngularSpring: "angular spring", A.Motor: "motor",
    }.get(type(part), type(part).__name__.lower())


def _finite(values: Iterable[float]) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def point_xy(bone: A.Bone, where: str) -> tuple[float, float]:
    """Where a bone's ``start``, ``mid`` or ``end`` is drawn."""
    (x0, y0), (x1, y1) = bone.start, bone.end
    if where == "start":
        return (x0, y0)
    if where == "end":
        return (x1, y1)
    return ((x0 + x1) / 2, (y0 + y1) / 2)


def _check_creature(c: A.Creature, err: _Errors) -> None:
    names: dict[str, object] = {}
    settings: set[str] = set()
    for p in c.body:
        if isinstance(p, A.Setting):
            if p.key in settings:
                err.add(f"creature '{c.name}' sets '{p.key.replace('_', ' ')}' twice", p.pos)
            settings.add(p.key)
            continue
        if p.name in names:
            other = names[p.name]
            err.add(f"duplicate name '{p.name}': already used by the {_kind_name(other)} "
                    f"'{p.name}'", p.pos)
        else:
            names[p.name] = p
    bones = {p.name: p for p in c.body if isinstance(p, A.Bone)}
    if not bones:
        err.add(f"creature '{c.name}' has no bones; expected at least one 'bone'", c.pos)

    def bone_of(ref: A.Point, owner: A.NamedPart) -> A.Bone | None:
        found = names.get(ref.bone)
        if isinstance(found, A.Bone):
            return found
        what = f"the {_kind_name(found)} '{ref.bone}'" if found is not None else \
            _unknown(ref.bone, bones)
        err.add(f"{_kind_name(owner)} '{owner.name}' needs a bone point, found {what}",
                ref.pos, owner.pos)
        return None

    def joint_of(name: str, owner: A.NamedPart) -> A.Joint | None:
        found = names.get(name)
        if isinstance(found, A.Joint):
            return found
        what = f"the {_kind_name(found)} '{name}'" if found is not None else \
            _unknown(name, [p.name for p in c.body if isinstance(p, A.Joint)])
        err.add(f"{_kind_name(owner)} '{owner.name}' needs a joint, found {what}",
                owner.pos)
        return None

    def nonneg(owner: A.NamedPart, key: str, value: float | None,
               strict: bool = False) -> None:
        if value is None:
            return
        bad = not math.isfinite(value) or (value <= 0 if strict else value < 0)
        if bad:
            want = "positive" if strict else "zero or positive"
            err.add(f"{_kind_name(owner)} '{owner.name}': {key} must be {want}, "
                    f"found {value!r}", owner.pos)

    extent = max((abs(v) for b in bones.values() for xy in (b.start, b.end) for v in xy),
                 default=1.0)
    for p in c.body:
        if isinstance(p, A.Bone):
            if not _finite((*p.start, *p.end)):
                err.add(f"bone '{p.name}' has a coordinate that is not finite", p.pos)
            elif math.dist(p.start, p.end) <= 0.0:
                err.add(f"bone '{p.name}' has zero length: it starts and ends at "
                        f"{p.start!r}", p.pos)
            nonneg(p, "mass", p.mass, strict=True)
            nonneg(p, "radius", p.radius, strict=True)
            nonneg(p, "friction", p.friction)
        elif isinstance(p, A.Joint):
            ba, bb = bone_of(p.a, p), bone_of(p.b, p)
            if ba is not None and bb is not None:
                if ba.name == bb.name:
                    err.add(f"joint '{p.name}' joins bone '{ba.name}' to itself; expected "
                            "two different bones", p.pos)
                else:
                    pa, pb = point_xy(ba, p.a.where), point_xy(bb, p.b.where)
                    gap = math.dist(pa, pb)
                    if gap > JOINT_TOLERANCE * max(1.0, extent):
                        err.add(
                            f"joint '{p.name}' joins {p.a.bone}.{p.a.where} at {pa!r} and "
                            f"{p.b.bone}.{p.b.where} at {pb!r}, which do not touch "
                            f"({gap:.6g} apart)", p.pos)
            if p.limit is not None:
                lo, hi = p.limit
                if not (-360.0 <= lo < hi <= 360.0):
                    err.add(f"joint '{p.name}': limit must be two angles in degrees with "
                            f"-360 <= low < high <= 360, found {lo!r} {hi!r}", p.pos)
        elif isinstance(p, A.Spring):
            ba, bb = bone_of(p.a, p), bone_of(p.b, p)
            if ba is not None and bb is not None and ba.name == bb.name:
                err.add(f"spring '{p.name}' joins two points of bone '{ba.name}'; expected "
                        "points of two different bones", p.pos)
            nonneg(p, "stiffness", p.stiffness)
            nonneg(p, "damping", p.damping)
            if p.lengths is not None:
                lc, lr, ls = p.lengths
                if not (_finite(p.lengths) and 0 < lc <= lr <= ls):
                    err.add(f"spring '{p.name}': lengths must be contracted <= relaxed <= "
                            f"stretched, all positive, found {lc!r} {lr!r} {ls!r}", p.pos)
        elif isinstance(p, A.Claw):
            bone_of(p.at, p)
        elif isinstance(p, A.AngularSpring):
            joint_of(p.joint, p)
            nonneg(p, "stiffness", p.stiffness)
            nonneg(p, "damping", p.damping)
            if p.angles is not None and not (
                _finite(p.angles) and all(-360.0 <= a <= 360.0 for a in p.angles)
            ):
                err.add(f"angular spring '{p.name}': angles must be degrees between -360 and "
                        f"360, found {' '.join(map(repr, p.angles))}", p.pos)
        elif isinstance(p, A.Motor):
            joint_of(p.joint, p)
            nonneg(p, "speed", p.speed)
            nonneg(p, "torque", p.torque, strict=True)
        elif isinstance(p, A.Setting):
            v = p.value
            if p.key == "floor_friction" and not (math.isfinite(v) and v >= 0):
                err.add(f"floor friction must be zero or positive, found {v!r}", p.pos)
            elif p.key == "duration" and not (math.isfinite(v) and 0 < v <= 3600):
                err.add(f"duration must be between 0 and 3600 seconds, found {v!r}", p.pos)
            elif p.key == "gravity" and not math.isfinite(v):
                err.add(f"gravity must be finite, found {v!r}", p.pos)


class _Tables:
    """What checking trees against one creature looks up, built once per creature
    (not per tree: a creature with thousands of parts and a tree for each made
    :func:`check` quadratic)."""

    __slots__ = ("parts", "active", "opcodes")

    def __init__(self, creature: A.Creature) -> None:
        #: every named part (settings have no name)
        self.parts: dict[str, A.Part] = {
            p.name: p for p in creature.body if not isinstance(p, A.Setting)}
        #: active components in op-code order
        self.active: dict[str, A.ActivePart] = {p.name: p for p in creature.active}
        self.opcodes = A.OpTable.of(creature)


def _tables(creature: A.Creature) -> _Tables:
    return _Tables(creature)


def _check_expr(tree: A.Expr, creature: A.Creature, err: _Errors,
                fallback: Pos | None, tables: _Tables | None = None,
                lets: dict[str, Type | None] | None = None) -> Type | None:
    """Type of ``tree``, or None if it is ill-typed (errors recorded). Iterative.
    ``lets`` are the lets the tree may use, with their types (None: ill-typed,
    already reported)."""
    parts = (tables or _tables(creature)).parts
    scope = lets or {}

    def where(node: A.Expr) -> Pos | None:
        return node.pos or fallback

    def step(node: A.Expr, kids: list[Type | None]) -> Type | None:
        if isinstance(node, A.Num):
            if not (isinstance(node.value, float) and math.isfinite(node.value)):
                err.add(f"number constants must be finite floats, found {node.value!r}",
                        where(node))
                return None
            return Type.NUM
        if isinstance(node, A.Bool):
            return Type.BOOL
        if isinstance(node, A.Sensor):
            if node.kind not in A.SENSOR_ARGS:
                err.add(f"unknown sensor '{node.kind}'", where(node))
                return None
            if node.kind == "azimuth":
                err.add(_AZIMUTH, where(node))
                return None
            kinds = A.SENSOR_ARGS[node.kind]
            if len(node.args) != len(kinds):
                err.add(f"{node.kind} takes {len(kinds)} argument(s), found "
                        f"{len(node.args)}", where(node))
                return None
            ok = True
            for name, kind in zip(node.args, kinds):
                found = parts.get(name)
                if found is None or _kind_name(found) != kind:
                    what = (f"the {_kind_name(found)} '{name}'" if found is not None
                            else _unknown(name, [n for n, p in parts.items()
                                                 if _kind_name(p) == kind]))
                    err.add(f"{node.kind} expects a {kind} of creature '{creature.name}', "
                            f"found {what}", where(node))
                    ok = False
            return A.SENSOR_TYPES[node.kind] if ok else None
        if isinstance(node, A.Ref):
            if node.name not in scope:
                err.add(_unknown(node.name, scope) + " (a reference needs a let of its "
                        "controller defined above it)", where(node))
                return None
            have = scope[node.name]
            if have is not None and have is not node.type:
                err.add(f"reference '{node.name}' says {node.type.value}, but its let is "
                        f"{have.value}", where(node))
                return None
            return have
        known = [k for k in kids if k is not None]
        if len(known) < len(kids):
            # The child already reported; still give a type where it is known,
            # so one mistake does not cascade into many.
            return _result_type(node)
        if isinstance(node, A.Unary):
            if node.op not in A.UNARY_NUM_OPS and node.op not in A.UNARY_BOOL_OPS:
                err.add(f"unknown unary operator {node.op!r}", where(node))
                return None
            want = node.operand_type
            if known[0] is not want:
                shown = "'not'" if node.op == "not" else f"'{node.op}'"
                err.add(f"{shown} expects a {want.value} operand, found "
                        f"{known[0].value}", where(node.operand), where(node))
            return node.type
        if isinstance(node, A.Binary):
            if node.op not in (*A.ARITH_OPS, *A.COMPARE_OPS, *A.LOGIC_OPS):
                err.add(f"unknown binary operator {node.op!r}", where(node))
                return None
            want = node.operand_type
            for side, k, child in (("left", known[0], node.left),
                                   ("right", known[1], node.right)):
                if k is not want:
                    err.add(f"'{node.op}' expects {want.value} operands, found {k.value} "
                            f"on the {side}", where(child), where(node))
            return node.type
        if isinstance(node, A.If):
            c, t, e = known
            if c is not Type.BOOL:
                err.add(f"the condition of 'if' must be Bool, found {c.value}",
                        where(node.cond), where(node))
            if t is not e:
                err.add(f"the branches of 'if' must have the same type, found then: "
                        f"{t.value}, else: {e.value}", where(node.orelse), where(node))
                return None
            return t
        err.add(f"not an expression node: {type(node).__name__}", fallback)
        return None

    return A.fold(tree, step)


def _result_type(node: A.Expr) -> Type | None:
    try:
        return node.type
    except (KeyError, AttributeError):
        return None


def _check_controller(ctl: A.Controller | A.Sequence, creature: A.Creature,
                      err: _Errors, tables: _Tables | None = None) -> None:
    tables = tables or _tables(creature)
    if ctl.every is not None and not (math.isfinite(ctl.every) and ctl.every > 0):
        err.add(f"'every' must be a positive number of seconds, found {ctl.every!r}", ctl.pos)
    if isinstance(ctl, A.Sequence):
        if ctl.table != tables.opcodes:
            err.add(f"sequence '{ctl.name}' was made for a body with other active components "
                    f"than creature '{creature.name}'", ctl.pos)
        return
    active = tables.active
    others = tables.parts
    lets = _check_lets(ctl, creature, err, tables)
    seen: set[str] = set()
    for a in ctl.assigns:
        part = active.get(a.target)
        if part is None:
            found = others.get(a.target)
            if found is not None:
                err.add(f"'{a.target}' is a {_kind_name(found)} of creature '{creature.name}', "
                        "not an active component; expected a spring, claw, angular spring "
                        "or motor", a.pos)
            else:
                close = difflib.get_close_matches(a.target, list(active), n=1)
                err.add(f"creature '{creature.name}' has no active component '{a.target}'"
                        + (f"; did you mean '{close[0]}'?" if close else "")
                        + (f" (expected one of {', '.join(active)})" if active else ""), a.pos)
            _check_expr(a.expr, creature, err, a.pos, tables, lets)
            continue
        if a.target in seen:
            err.add(f"component '{a.target}' gets a second tree; expected exactly one", a.pos)
        seen.add(a.target)
        got = _check_expr(a.expr, creature, err, a.pos, tables, lets)
        want = root_type(part)
        if got is not None and got is not want:
            states = "/".join(A.STATES[part.kind])
            err.add(f"{_kind_name(part)} '{a.target}' takes a {want.value} tree (its value "
                    f"picks {states}), found {got.value}", a.expr.pos, a.pos)
    missing = [n for n in active if n not in seen]
    if missing:
        listed = ", ".join(f"{_kind_name(active[n])} '{n}'" for n in missing)
        err.add(f"controller '{ctl.name}' gives no tree for {listed}; every active component "
                "needs exactly one", ctl.pos)


def _check_lets(ctl: A.Controller, creature: A.Creature, err: _Errors,
                tables: _Tables) -> dict[str, Type | None]:
    """Check the lets in order, each against the ones above it; their types.
    A let may not share a name with a part of the creature: ``angle(x)`` names a
    part, so a let ``x`` would read as one thing here and another there."""
    lets: dict[str, Type | None] = {}
    for lt in ctl.lets:
        if lt.name in lets:
            err.add(f"duplicate let '{lt.name}' in controller '{ctl.name}'", lt.pos)
        found = tables.parts.get(lt.name)
        if found is not None:
            err.add(f"let '{lt.name}' has the name of the {_kind_name(found)} '{lt.name}' of "
                    f"creature '{creature.name}'; choose another name", lt.pos)
        got = _check_expr(lt.expr, creature, err, lt.pos, tables, lets)
        lets.setdefault(lt.name, got)
    return lets


def check(module: A.Module) -> A.Module:
    """Check a whole module; returns it unchanged or raises :class:`DslTypeError`.
    Linear in the size of the module: each creature's tables are built once."""
    err = _Errors(module)
    seen: dict[str, A.Decl] = {}
    creatures: dict[str, A.Creature] = {}
    tables: dict[str, _Tables] = {}  # per creature, built when first needed
    for d in module.decls:
        if d.name in seen:
            err.add(f"duplicate declaration '{d.name}'", d.pos)
        seen.setdefault(d.name, d)
        if isinstance(d, A.Creature):
            creatures.setdefault(d.name, d)
            _check_creature(d, err)
    for d in module.decls:
        if isinstance(d, (A.Controller, A.Sequence)):
            creature = creatures.get(d.creature)
            if creature is None:
                known = ", ".join(creatures) or "none in this file"
                err.add(f"unknown creature '{d.creature}' (known: {known})", d.pos)
                continue
            if d.creature not in tables:
                tables[d.creature] = _tables(creature)
            _check_controller(d, creature, err, tables[d.creature])
    err.raise_if_any()
    return module


def check_creature(creature: A.Creature) -> A.Creature:
    """Check one creature on its own."""
    err = _Errors(None)
    _check_creature(creature, err)
    err.raise_if_any()
    return creature


def check_controller(ctl: A.Controller | A.Sequence, creature: A.Creature,
                     module: A.Module | None = None) -> A.Controller | A.Sequence:
    """Check one controller or sequence against its creature. Anything else
    (None, a name, a module) is a TypeError saying what was given."""
    if not isinstance(creature, A.Creature):
        raise TypeError(f"the creature must be a gpdsl Creature (module.creature(NAME)), "
                        f"not {_kind(creature)}")
    if not isinstance(ctl, (A.Controller, A.Sequence)):
        raise TypeError(f"the controller must be a gpdsl Controller or Sequence "
                        f"(module.find(NAME)), not {_kind(ctl)}")
    err = _Errors(module)
    if ctl.creature != creature.name:
        err.add(f"{'sequence' if isinstance(ctl, A.Sequence) else 'controller'} "
                f"'{ctl.name}' is for creature '{ctl.creature}', not '{creature.name}'",
                ctl.pos)
    else:
        _check_controller(ctl, creature, err)
    err.raise_if_any()
    return ctl


def _kind(value: object) -> str:
    if value is None:
        return "None (is the name misspelt? module.creature() and module.find() "\
            "return None for a name they do not have)"
    if isinstance(value, str):
        return f"the string {value!r} (look it up first: module.find({value!r}))"
    return f"a {type(value).__name__}"


def check_expr(tree: A.Expr, creature: A.Creature) -> Type:
    """The type of ``tree`` in the context of ``creature``, or DslTypeError."""
    err = _Errors(None)
    t = _check_expr(tree, creature, err, tree.pos)
    err.raise_if_any()
    assert t is not None
    return t
